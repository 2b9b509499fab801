"""Classes of bad input beyond the fields' own checks: integers of any size, paths that are not
readable regular files, serve --host, q0 outside the joints' limits, extends: chains, values
that overflow inside a run, and the folders a refused command leaves behind.

Each case runs ``main(argv)`` as test_bad_input does (exit 2, exactly one short
``hpf-pin: error:`` line, no traceback) and also checks that no folder was created: the
folders under the case's directory are the same before and after. A FIFO is never opened
for reading: were it, the command would block, and an alarm fails the case after 60 s.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
import yaml

from hpf_pin.cli import main

from .test_bad_input import FLAGS, MASS2, RAW, _one_line, command, run, run_text, run_urdf, view, write_config

D = "9" * 5000  # an integer past Python's int-string limit (4300 digits)
SHORT = {"simulation.duration": 0.05, "simulation.settle_time": 0.0}
NOBODY = "tcp://127.0.0.1:1"  # nothing listens there


def _text_with(old: str, new: str) -> str:
    text = yaml.safe_dump(RAW, sort_keys=False)
    assert old in text
    return text.replace(old, new)


def study(kind: str, *extra: str):
    """``hpf-pin sweep|tune CONFIG EXTRA --out TMP/o`` on a short run of the paper preset."""
    def build(tmp, saved):
        return [kind, write_config(tmp, SHORT), *extra, "--out", str(tmp / "o")]
    return build


def with_file(name: str, make, argv):
    """``make(tmp / name)`` first (a FIFO, a symlink...), then the command ``argv(tmp, saved)``."""
    def build(tmp, saved):
        make(tmp / name)
        return argv(tmp, saved)
    return build


def fifo(p: Path) -> None:
    os.mkfifo(p)


def loop(p: Path) -> None:
    os.symlink(p.name, p)


def dangling(p: Path) -> None:
    os.symlink("nowhere.yaml", p)


def _urdf_to(d: Path, make) -> None:
    """The saved run's config names d/arm.urdf, made by ``make``."""
    text = (d / "config.yaml").read_text()
    (d / "config.yaml").write_text(text.replace(yaml.safe_load(text)["robot"]["urdf"], str(d / "arm.urdf")))
    make(d / "arm.urdf")


def config_at(path: str):
    return lambda tmp, saved: ["run", path.format(tmp=tmp), *FLAGS, "--out", str(tmp / "o")]


def urdf_at(path: str):
    return lambda tmp, saved: run({"robot.urdf": path.format(tmp=tmp)})(tmp, saved)


def extends(ref: str):
    return lambda tmp, saved: run_text(f"extends: {ref}\n")(tmp, saved)


def chain(n: int):
    """c0.yaml extends c1.yaml ... extends c{n}.yaml, the paper preset."""
    def build(tmp, saved):
        write_config(tmp, None, name=f"c{n}.yaml")
        for i in range(n):
            (tmp / f"c{i}.yaml").write_text(f"extends: c{i + 1}.yaml\n")
        return ["run", str(tmp / "c0.yaml"), *FLAGS, "--out", str(tmp / "o")]
    return build


def nested(kind: str, *extra: str):
    """A command whose --out (a/b/c, none of which exists) is made, then refused by an unreachable cluster."""
    def build(tmp, saved):
        base = dict(RAW, runs=[{"name": "A"}, {"name": "B"}]) if kind == "compare" else RAW
        return [kind, write_config(tmp, SHORT, base), *extra, "--scheduler", NOBODY, "--out", str(tmp / "a/b/c")]
    return build


CASES = [
    # integers of any size: refused at reading, the value abbreviated
    ("set-5000-digits", study("sweep", "--set", f"controller.K_pp={D}"),
     ["--set: controller.K_pp: 0: 99999999999999999999... (5000 digits): too many digits for a number"]),
    ("set-5000-digits-in-a-list", study("sweep", "--set", f"controller.K_pp=[1,{D}]"), ["0.1:", "(5000 digits)"]),
    ("set-5000-digit-index", study("sweep", "--set", f"controller.K_d.0.{D}=1"),
     ["the key or index 99999999999999999999... (5000 digits) is longer than 200 characters"]),
    ("sample-choice-5000-digits", study("sweep", "--sample", f"controller.K_pp=choice(1,{D})"),
     ["--sample controller.K_pp", "(5000 digits): too many digits"]),
    ("sample-uniform-5000-digits", study("sweep", "--sample", f"controller.K_pp=uniform(1,{D})"),
     ["--sample controller.K_pp: '99999999999999999999... (5000 digits)'"]),
    ("tune-param-5000-digits", study("tune", "--param", f"controller.K_pp=choice(1,{D})"),
     ["--param controller.K_pp", "(5000 digits)"]),
    ("samples-5000-digits", study("sweep", "--set", "controller.K_pp=1,2", "--samples", D),
     ["--samples: '99999999999999999999... (5000 digits)': expected a whole number from 1 to"]),
    ("seed-5000-digits", study("sweep", "--set", "controller.K_pp=1,2", "--seed", D), ["--seed", "(5000 digits)"]),
    ("duration-5000-digits", run(None, "--duration", D), ["--duration: 99999999999999999999... (5000 digits): "
                                                          "expected a finite number > 0"]),
    ("yaml-5000-digits", run_text(_text_with("K_pp: 25.0", f"K_pp: {D}")),
     ["c.yaml: controller.K_pp: 99999999999999999999... (5000 digits): too many digits for a number"]),
    ("yaml-5000-digits-negative", run_text(_text_with("K_pp: 25.0", f"K_pp: -{D}")), ["controller.K_pp: -9999"]),
    ("yaml-3000-hex-digits", run_text(_text_with("K_pp: 25.0", "K_pp: 0x" + "f" * 3000)),
     ["controller.K_pp: 0xffffffffffffffffff... (3002 characters): too many digits"]),
    ("yaml-5000-digits-in-a-base", with_file("base.yaml", lambda p: p.write_text(_text_with("K_pp: 25.0",
                                                                                             f"K_pp: {D}")),
                                             extends("base.yaml")),
     ["base.yaml: controller.K_pp: 99999999999999999999... (5000 digits)"]),
    ("urdf-5000-digit-mass", run_urdf(MASS2, f'<mass value="{D}"/>'),
     ["robot.urdf: arm.urdf does not parse: Inertial: mass [99999999999999999999..."]),
    # paths that are not readable regular files: say which, read nothing
    ("config-fifo", with_file("c.yaml", fifo, config_at("{tmp}/c.yaml")), ["is a FIFO (a named pipe), not a config"]),
    ("config-symlink-loop", with_file("c.yaml", loop, config_at("{tmp}/c.yaml")), ["c.yaml' is a symlink loop"]),
    ("config-dangling-symlink", with_file("c.yaml", dangling, config_at("{tmp}/c.yaml")),
     ["c.yaml' is a symlink to 'nowhere.yaml', which does not exist"]),
    ("config-device", config_at("/dev/zero"), ["config file '/dev/zero' is a device, not a config file"]),
    ("config-device-null", config_at("/dev/null"), ["config file '/dev/null' is a device"]),
    ("config-under-a-file", with_file("f", lambda p: p.write_text("x"), config_at("{tmp}/f/c.yaml")),
     ["does not exist (a part of its path is a file, not a folder)"]),
    ("urdf-fifo", with_file("arm.urdf", fifo, urdf_at("arm.urdf")), ["robot.urdf: file", "arm.urdf' is a FIFO"]),
    ("urdf-symlink-loop", with_file("arm.urdf", loop, urdf_at("arm.urdf")),
     ["robot.urdf: file", "arm.urdf' is a symlink loop"]),
    ("urdf-device", urdf_at("/dev/zero"), ["robot.urdf: file '/dev/zero' is a device, not a URDF"]),
    ("urdf-dangling", with_file("arm.urdf", dangling, urdf_at("arm.urdf")), ["nowhere.yaml' does not exist"]),
    ("extends-fifo", with_file("base.yaml", fifo, extends("base.yaml")),
     ["extends: 'base.yaml': file", "is a FIFO (a named pipe), not a config file"]),
    ("extends-symlink-loop", with_file("base.yaml", loop, extends("base.yaml")), ["base.yaml' is a symlink loop"]),
    ("extends-device", extends("/dev/zero"), ["extends: '/dev/zero': file '/dev/zero' is a device"]),
    ("init-fifo", with_file("arm.urdf", fifo, lambda tmp, saved: ["init", str(tmp / "arm.urdf"), "--out",
                                                                   str(tmp / "x.yaml")]),
     ["robot: URDF file", "arm.urdf' is a FIFO"]),
    ("init-symlink-loop", with_file("arm.urdf", loop, lambda tmp, saved: ["init", str(tmp / "arm.urdf")]),
     ["arm.urdf' is a symlink loop"]),
    ("init-device", command("init", "/dev/zero"), ["robot: URDF file '/dev/zero' is a device, not a URDF"]),
    ("init-folder", command("init", "{tmp}/"), ["is a folder, not a URDF"]),
    ("inspect-fifo", with_file("arm.urdf", fifo, lambda tmp, saved: ["inspect", str(tmp / "arm.urdf")]),
     ["arm.urdf' is a FIFO"]),
    ("view-log-fifo", view(lambda d: (d / "log.npz").unlink() or os.mkfifo(d / "log.npz")),
     ["log.npz' is a FIFO (a named pipe), not a log"]),
    ("view-config-symlink-loop", view(lambda d: (d / "config.yaml").unlink() or loop(d / "config.yaml")),
     ["config.yaml' is a symlink loop"]),
    ("view-metrics-fifo", view(lambda d: (d / "metrics.json").unlink() or os.mkfifo(d / "metrics.json")),
     ["metrics.json' is a FIFO"]),
    ("view-run-json-folder", view(lambda d: (d / "run.json").unlink() or (d / "run.json").mkdir()),
     ["run.json' is a folder"]),
    ("view-urdf-fifo", view(lambda d: _urdf_to(d, fifo)), ["arm.urdf' is a FIFO"]),
    ("view-a-fifo", with_file("run", fifo, command("view", "{tmp}/run", "--html", "{tmp}/p.html")),
     ["not a saved run: '", "run' is a FIFO (a named pipe), not a run folder"]),
    ("view-a-symlink-loop", with_file("run", loop, command("view", "{tmp}/run", "--html", "{tmp}/p.html")),
     ["run' is a symlink loop"]),
    ("view-a-file", command("view", "{file}", "--html", "{tmp}/p.html"), ["file.txt' is a file, not a run folder"]),
    ("view-a-device", command("view", "/dev/zero", "--html", "{tmp}/p.html"), ["'/dev/zero' is a device"]),
    # serve --host: an address of this machine, checked before the server starts
    ("serve-not-a-host", command("serve", "--host", "not a host!"),
     ["--host: 'not a host!': not an IP address or a host name; give an IPv4 address of this machine"]),
    ("serve-empty-host", command("serve", "--host", ""), ["--host: '': not an IP address"]),
    ("serve-not-this-machine", command("serve", "--host", "8.8.8.8"),
     ["--host: '8.8.8.8': cannot listen there (Cannot assign requested address)"]),
    ("serve-ipv6", command("serve", "--host", "::1"), ["--host: '::1': an IPv6 address; the meshcat server listens "
                                                       "on IPv4 only"]),
    ("serve-no-such-name", command("serve", "--host", "no-such-host.invalid"), ["--host: 'no-such-host.invalid': "
                                                                                "the host name does not resolve"]),
    # robot.q0 within the joints' limits
    ("q0-1e308", run({"robot.q0": [1e308, 0]}),
     ["robot.q0.0: 1e+308: joint 'joint1' must be within its URDF limits [-3.14159, 3.14159] rad"]),
    ("q0-past-a-limit", run({"robot.q0": [0, "-pi"]}), ["robot.q0.1: -3.14159: joint 'joint2' must be within"]),
    ("q0-negative-1e308", run({"robot.q0": [0, -1e308]}), ["robot.q0.1: -1e+308: joint 'joint2'"]),
    # an extends: chain longer than the bound names its first file
    ("extends-1000-deep", chain(1000), ["c0.yaml: extends: a chain of more than 50 files (c0.yaml -> c1.yaml -> ... "
                                        "-> c49.yaml -> c50.yaml); at most 50 files"]),
    # refused after making its folders: none is left
    ("view-html-nested-zmq", lambda tmp, saved: ["view", str(saved), "--html", str(tmp / "new/sub/x.html"),
                                                 "--zmq-url", NOBODY], [f"no meshcat server answers at {NOBODY}"]),
    ("run-viz-nested-out", lambda tmp, saved: ["run", write_config(tmp, SHORT), *FLAGS, "--viz", "--zmq-url", NOBODY,
                                               "--out", str(tmp / "a/b/c")], ["no meshcat server answers"]),
    ("sweep-scheduler-nested-out", nested("sweep", "--set", "controller.K_pp=10,20"),
     [f"--scheduler: {NOBODY}: cannot reach a Dask scheduler there"]),
    ("compare-scheduler-nested-out", nested("compare"), [f"--scheduler: {NOBODY}: cannot reach"]),
    ("tune-scheduler-nested-out", nested("tune", "--trials", "2"), [f"--scheduler: {NOBODY}: cannot reach"]),
]


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A short run folder to view."""
    root = tmp_path_factory.mktemp("saved")
    assert main(["run", write_config(root, SHORT), *FLAGS, "--out", str(root / "run")]) == 0
    return root / "run"


def _folders(root: Path) -> set[str]:
    return {os.path.relpath(d, root) for d, _, _ in os.walk(root)}


@pytest.fixture
def no_hang():
    """A command that blocks (say, on a FIFO opened for reading) fails its case after 60 s, instead of hanging."""
    def on_alarm(signum, frame):
        raise TimeoutError("the command blocked for 60 s")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.alarm(60)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


@pytest.mark.parametrize("build, words", [pytest.param(b, w, id=i) for i, b, w in CASES])
def test_bad_input_is_one_short_line_exit_2_and_no_folder_made(build, words, tmp_path, saved, capfd, no_hang,
                                                                monkeypatch):
    monkeypatch.chdir(tmp_path)
    argv = build(tmp_path, saved)
    before = _folders(tmp_path)
    capfd.readouterr()
    line = _one_line(main(argv), capfd, words)
    assert len(line) < 400, line  # a long value is abbreviated
    assert _folders(tmp_path) == before  # the command made no folder, or removed those it made


def test_a_folder_that_was_there_stays_and_only_what_the_command_made_goes(tmp_path, capfd):
    """A refused sweep removes the folders it made (keep/a/b) and none that was there: not keep, nor the user's
    empty keep/mine, whether --out is below them or is keep itself."""
    (tmp_path / "keep" / "mine").mkdir(parents=True)
    cfg = write_config(tmp_path, SHORT)
    for out in ("keep/a/b", "keep"):
        argv = ["sweep", cfg, "--set", "controller.K_pp=10,20", "--scheduler", NOBODY, "--out", str(tmp_path / out)]
        _one_line(main(argv), capfd, [])
        assert _folders(tmp_path) == {".", "keep", "keep/mine"}, out


def test_q0_on_a_limit_and_a_50_file_chain_are_fine(tmp_path):
    from hpf_pin.config import load_config
    from hpf_pin.scenario import build_scenario

    build_scenario(load_config(write_config(tmp_path, {"robot.q0": [3.14159, -3.14159]})))  # exactly on the limits
    cfg = chain(49)(tmp_path, None)[1]  # c0 .. c49: 50 files
    assert load_config(cfg).controller.K_pp == 25.0


def test_a_file_without_read_permission_is_named(tmp_path, monkeypatch):
    """Root reads any file, so the permission is taken away in os.access's answer."""
    from hpf_pin.errors import ConfigError
    from hpf_pin.guards import readable_file

    (tmp_path / "c.yaml").write_text("a: 1\n")
    monkeypatch.setattr(os, "access", lambda path, mode: False)
    with pytest.raises(ConfigError, match=r"config file '.*c\.yaml' cannot be read \(no read permission\)"):
        readable_file(tmp_path / "c.yaml", "config file", "config file")


def test_a_huge_integer_is_printed_without_str(tmp_path):
    """Values reach the messages whatever their size (str() of a 5000-digit int raises)."""
    from hpf_pin.config import parse_config
    from hpf_pin.errors import ConfigError

    data = yaml.safe_load(yaml.safe_dump(RAW))
    data["controller"]["K_pp"] = [1, 10 ** 5000]
    with pytest.raises(ConfigError, match=r"controller.K_pp: \[1, an integer of about 5001 digits\]: expected"):
        parse_config(data)
    data["controller"]["K_pp"] = 1
    data["controller"]["rbf"]["nodes"] = -(10 ** 5000)
    with pytest.raises(ConfigError, match=r"controller.rbf.nodes: -an integer of about 5001 digits: must be >= 1"):
        parse_config(data)


def test_meshcat_finding_no_free_port_is_one_line(monkeypatch, capfd):
    """meshcat prints a line per port it tries; only our one error line gets through."""
    import sys

    from hpf_pin.viz import meshcat_server

    class Busy:
        def __init__(self, **kw):
            for port in range(6000, 7000):
                print(f"Port: {port} in use, trying another...", file=sys.stderr)
            raise Exception("Could not find an available port in the range: [6000, 7000)")

    monkeypatch.setattr(meshcat_server, "_bridge_class", lambda: Busy)
    assert main(["serve"]) == 2
    out, err = capfd.readouterr()
    lines = err.strip().splitlines()  # the line saying a server starts, then the error
    assert len(lines) == 2 and lines[0].startswith("hpf-pin: meshcat server;"), err
    assert lines[1] == ("hpf-pin: error: the meshcat server cannot listen on 127.0.0.1: Could not find an available "
                        "port in the range: [6000, 7000)"), err
    assert "Port:" not in out + err


# ------------------------------------------------------------------ values that overflow inside a run
def test_an_overflowing_gain_is_diverged_in_run_and_in_a_sweep_row(tmp_path, capfd):
    """controller.K_fp = 1e308: the first period is not finite. `run` exits 1 calling it diverged, with its
    stability check on; the sweep's worker makes the row diverged with the same reason, not an internal error."""
    from hpf_pin.stability import check_stability
    from hpf_pin.study.spec import load_study
    from hpf_pin.study.worker import run_task

    cfg = write_config(tmp_path, {**SHORT, "controller.K_fp": 1e308})
    assert main(["run", cfg, "--no-progress", "--no-figure", "--out", str(tmp_path / "o")]) == 1
    err = capfd.readouterr().err
    errors = [x for x in err.splitlines() if x.startswith("hpf-pin: error:")]
    assert len(errors) == 1 and errors[0].startswith("hpf-pin: error: the run diverged: "), err
    assert "spectral radius inf" in err and "internal error" not in err and "Traceback" not in err
    reason = errors[0].removeprefix("hpf-pin: error: the run diverged: ").rsplit("; the log up to then", 1)[0]

    tasks = load_study(write_config(tmp_path, SHORT, name="s.yaml"), ["controller.K_fp=1e308,1e307"]).tasks()
    rows = [run_task(t) for t in tasks]
    assert [r["status"] for r in rows] == ["diverged", "diverged"], rows
    assert rows[0]["diverged"] == reason and rows[0]["error"] == ""

    from hpf_pin.config import load_config
    from hpf_pin.scenario import build_scenario

    rep = check_stability(build_scenario(load_config(cfg)))
    assert not rep.stable and rep.spectral_radius == float("inf")


@pytest.mark.slow
def test_a_sweep_of_overflowing_gains_has_diverged_rows_and_its_reports(tmp_path, capfd):
    """The CLI sweep (an embedded cluster): rows diverged, exit 0, summary and figure written (1e308 on an axis
    cannot be laid out: left out of the figure)."""
    from hpf_pin.study.report import typed_rows

    cfg = write_config(tmp_path, SHORT)
    argv = ["sweep", cfg, "--set", "controller.K_fp=1e308,1e307,100", "--workers", "1", "--no-progress",
            "--out", str(tmp_path / "s")]
    assert main(argv) == 0, capfd.readouterr().err
    rows = typed_rows(tmp_path / "s" / "results.csv")
    assert [r["status"] for r in rows] == ["diverged", "diverged", "ok"]
    assert (tmp_path / "s" / "figure.png").stat().st_size > 0 and (tmp_path / "s" / "summary.md").is_file()
    assert "internal error" not in capfd.readouterr().err


def test_a_distribution_near_the_largest_float_has_a_finite_centre():
    """The centre, where a study validates its draws, does not overflow (a * b, a + b would)."""
    import math

    from hpf_pin.study.distributions import parse_distribution

    for text in ("loguniform(1e300, 1e308)", "uniform(1e308, 1.7e308)", "uniform(-1.7e308, -1e308)"):
        c = parse_distribution(text, "--sample x").center()
        assert math.isfinite(c) and abs(c) >= 1e300, (text, c)
