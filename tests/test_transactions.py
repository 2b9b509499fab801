"""Outputs as transactions: a run or comparison folder is replaced as a whole, only over what hpf_pin wrote.

The property tests inject a fault at the n-th file-system call of the real :func:`write_run`
(an ``open``, a ``write`` on a file it opened, ``os.mkdir``, ``os.fsync``, ``os.rename``,
``os.replace``, ``os.unlink``, ``os.rmdir``), either once (an error: later calls work, the
cleanup runs) or from then on (a crash: nothing after it reaches the disk), and check that
the next command finds the old complete run or the new complete run, never a mix.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import itertools
import json
import os
import pickle
import resource
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hpf_pin import outputs
from hpf_pin.cli import main
from hpf_pin.config import load_config, preset_path
from hpf_pin.errors import ConfigError
from hpf_pin.outputs import WriteError, read_manifest, recover, replaced_folder, verify
from hpf_pin.runfolder import read_run, write_run
from hpf_pin.scenario import build_scenario

from .conftest import CONFIGS, ROOT, TWO_LINK

FLAGS = ["--no-progress", "--no-check"]


# ------------------------------------------------------------------ a run, before and after
@pytest.fixture(scope="module")
def runs():
    """(config, the earlier run: 60 periods, the new run: 100 periods) of the paper preset; built once."""
    cfg = load_config(preset_path("paper"), {"simulation.duration": 0.1})
    new = build_scenario(cfg).run()
    assert new.steps == 100
    old = dataclasses.replace(new, arrays={k: v[:60].copy() for k, v in new.arrays.items()}, steps=60)
    return cfg, old, new


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def _bytes(folder: Path) -> dict[str, bytes]:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _complete(dest: Path) -> str:
    """The write_id of the complete run in ``dest`` (every file as its run.json lists it, no other file)."""
    manifest = read_manifest(dest)
    verify(dest, manifest)
    on_disk = sorted(p.relative_to(dest).as_posix() for p in dest.rglob("*") if p.is_file())
    assert on_disk == sorted(set(manifest.files) | {"run.json"}), on_disk
    saved = read_run(dest)
    assert len(saved.arrays["t"]) == saved.metrics["steps"]
    return manifest.write_id


# ------------------------------------------------------------------ fault injection
class Faults:
    """Counts file-system calls; the ``n``-th raises OSError, and with ``crash`` every later one too."""

    def __init__(self, n: int = 0, crash: bool = False):
        self.n, self.crash, self.calls, self.fired, self.kinds = n, crash, 0, False, set()

    def tick(self, what: str) -> None:
        self.calls += 1
        self.kinds.add(what)
        if self.calls == self.n or (self.crash and self.fired):
            self.fired = True
            raise OSError(errno.EIO, f"injected fault at call {self.calls} ({what})")


class _File:
    """A file object whose every ``write`` is a counted call."""

    def __init__(self, f, faults: Faults):
        self._f, self._faults = f, faults

    def write(self, data):
        self._faults.tick("write")
        return self._f.write(data)

    def __getattr__(self, name):
        return getattr(self._f, name)

    def __iter__(self):
        return iter(self._f)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self._f.close()


@contextlib.contextmanager
def injected(faults: Faults):
    """open in hpf_pin.outputs (where every file of a folder is opened), and the os calls a write makes
    (shutil.rmtree's and pathlib's too), go through ``faults``."""
    real_open = open

    def fake_open(*args, **kw):
        faults.tick("open")
        return _File(real_open(*args, **kw), faults)

    def counted(name):
        real = getattr(os, name)

        def call(*args, **kw):
            faults.tick(name)
            return real(*args, **kw)
        return call

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(outputs, "open", fake_open, raising=False)
        for name in ("mkdir", "fsync", "rename", "replace", "unlink", "rmdir"):
            mp.setattr(os, name, counted(name))
        yield faults


_EXAMPLES = itertools.count()


def _calls(runs, tmp_path, **kw) -> int:
    """The counted calls of a write_run over an earlier run (no fault)."""
    cfg, old, new = runs
    dest = tmp_path / "count" / "run"
    write_run(dest, old, cfg.model_copy(update={"name": "before"}), figure=False)
    with injected(Faults()) as faults:
        write_run(dest, new, cfg, **kw)
    return faults.calls


def _one_fault(runs, root: Path, template: Path | None, n: int, crash: bool, **kw) -> None:
    cfg, old, new = runs
    dest = root / "run"
    old_id = None
    if template is not None:
        shutil.copytree(template, dest)
        old_id = read_manifest(dest).write_id
    raised = False
    with injected(Faults(n, crash)):
        try:
            write_run(dest, new, cfg, **kw)
        except OSError:
            raised = True
    recover(dest)  # what the next command does first
    assert _hidden(root) == [], "a leftover survived the next command"
    found = _complete(dest) if dest.exists() else None  # no folder: only where there was none before
    assert (found == old_id) == raised, "a write that raised changed the folder, or one that returned did not"
    saved = read_run(dest) if found is not None else None
    if found == old_id and saved is not None:
        assert len(saved.arrays["t"]) == 60 and saved.metrics["name"] == "before"
    elif saved is not None:
        assert len(saved.arrays["t"]) == 100 and saved.metrics["name"] == cfg.name


def _property(runs, tmp_path, examples: int, **kw):
    cfg, old, _ = runs
    template = tmp_path / "template"
    write_run(template, old, cfg.model_copy(update={"name": "before"}), figure=kw.get("figure", False),
              csv=kw.get("csv", False))
    total = _calls(runs, tmp_path, **kw)
    assert total > 20  # the opens, writes, fsyncs and renames of a folder of several files

    @settings(max_examples=examples, deadline=None, database=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
    @given(n=st.integers(1, total + 2), crash=st.booleans(), had_old=st.booleans())
    def check(n, crash, had_old):
        root = tmp_path / f"e{next(_EXAMPLES)}"
        root.mkdir()
        _one_fault(runs, root, template if had_old else None, n, crash, **kw)

    check()


def test_a_fault_anywhere_in_write_run_leaves_the_old_run_or_the_new(runs, tmp_path):
    _property(runs, tmp_path, 500, figure=False)


@pytest.mark.slow
def test_a_fault_anywhere_in_write_run_with_figure_and_csv(runs, tmp_path):
    _property(runs, tmp_path, 20, figure=True, csv=True)


def test_the_faults_reach_every_kind_of_call_of_write_run(runs, tmp_path):
    """A fault at the first call fails the write, none does past the last; every kind of call is counted."""
    cfg, old, new = runs
    total = _calls(runs, tmp_path, figure=False)
    dest = tmp_path / "count" / "run"
    with injected(Faults(1)), pytest.raises(OSError):
        write_run(dest, old, cfg, figure=False)
    with injected(Faults(total + 1)) as faults:
        write_run(dest, old, cfg, figure=False)
    assert faults.calls == total and not faults.fired and _complete(dest)
    assert faults.kinds == {"open", "write", "mkdir", "fsync", "rename", "unlink", "rmdir"}


# ------------------------------------------------------------------ leftovers
def _leftover(tmp_path, runs, which: str) -> tuple[Path, str, str]:
    """A run folder and a leftover ``.run.hpf-pin-<which>`` holding another complete run."""
    cfg, old, new = runs
    dest, other = tmp_path / "run", tmp_path / "other"
    write_run(dest, new, cfg, figure=False)
    write_run(other, old, cfg, figure=False)
    os.rename(other, tmp_path / f".run.hpf-pin-{which}")
    return dest, read_manifest(dest).write_id, read_manifest(tmp_path / f".run.hpf-pin-{which}").write_id


def test_recover_puts_the_old_folder_back_when_the_new_never_arrived(runs, tmp_path):
    dest, _, old_id = _leftover(tmp_path, runs, "old")
    shutil.rmtree(dest)  # died between the two renames
    (tmp_path / ".run.hpf-pin-new").mkdir()
    saved = read_run(dest)  # the next read restores it
    assert read_manifest(dest).write_id == old_id and len(saved.arrays["t"]) == 60
    assert _hidden(tmp_path) == []


def test_recover_removes_what_a_finished_or_unfinished_write_left(runs, tmp_path):
    dest, new_id, _ = _leftover(tmp_path, runs, "old")
    assert recover(dest) == ["removed .run.hpf-pin-old"]
    (tmp_path / ".run.hpf-pin-new").mkdir()
    (tmp_path / ".run.hpf-pin-new" / "log.npz").write_bytes(b"half")
    assert recover(dest) == ["removed .run.hpf-pin-new"]
    assert _complete(dest) == new_id and _hidden(tmp_path) == []


def test_a_leftover_whose_writer_is_alive_is_left_to_it(runs, tmp_path):
    import fcntl

    dest, new_id, _ = _leftover(tmp_path, runs, "new")
    fd = os.open(tmp_path / ".run.hpf-pin-new", os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)  # as a writer holds its staging folder
    try:
        assert recover(dest) == [] and (tmp_path / ".run.hpf-pin-new").is_dir()
        with pytest.raises(ConfigError, match="another hpf-pin command is writing it now"):
            with replaced_folder(dest, wait=0.2):
                pass
    finally:
        os.close(fd)
    assert recover(dest) == ["removed .run.hpf-pin-new"] and _complete(dest) == new_id


def test_a_reader_never_sees_two_runs_mixed(runs, tmp_path):
    """One thread rewrites the folder with two different runs in turn while another reads it."""
    cfg, old, new = runs
    dest = tmp_path / "run"
    write_run(dest, old, cfg, figure=False)
    stop, seen, errors = threading.Event(), [], []

    def writer():
        try:
            for result in [new, old] * 6:
                write_run(dest, result, cfg, figure=False)
        except Exception as exc:  # noqa: BLE001 (reported, not a hang of the reader)
            errors.append(f"writer: {exc!r}")
        finally:
            stop.set()

    t = threading.Thread(target=writer)
    t.start()
    try:
        while not stop.is_set():
            try:
                saved = read_run(dest)
            except ConfigError as exc:
                errors.append(str(exc))
                continue
            seen.append((len(saved.arrays["t"]), saved.metrics["steps"]))
            time.sleep(0.002)  # as one command after another
    finally:
        t.join()
    assert errors == [] and seen and all(rows == steps for rows, steps in seen) and _hidden(tmp_path) == []


def test_two_writers_of_one_folder_take_turns(runs, tmp_path):
    cfg, old, new = runs
    dest, errors = tmp_path / "run", []

    def writer(result):
        try:
            for _ in range(6):
                write_run(dest, result, cfg, figure=False)
        except Exception as exc:  # noqa: BLE001
            errors.append(repr(exc))

    threads = [threading.Thread(target=writer, args=(r,)) for r in (old, new)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == [] and _complete(dest) and _hidden(tmp_path) == []


def _opened(path: Path) -> int:
    """How many descriptors of this process are open on ``path``."""
    fds = Path("/proc/self/fd")
    return sum(1 for fd in fds.iterdir() if os.path.realpath(fd) == str(path)) if fds.is_dir() else 0


def test_a_reader_that_waited_through_a_swap_holds_the_folder_swapped_in(runs, tmp_path):
    """The reader opens the old folder while a writer holds it; the writer swaps the new one in: the reader's
    lock must then be on the new one (a writer may not replace it while it reads)."""
    import fcntl

    if not Path("/proc/self/fd").is_dir():
        pytest.skip("needs /proc/self/fd to see the reader open the old folder")
    cfg, old, new = runs
    dest, staged = tmp_path / "run", tmp_path / "staged"
    write_run(dest, old, cfg, figure=False)
    write_run(staged, new, cfg, figure=False)
    new_id = read_manifest(staged).write_id
    fd = os.open(dest, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)  # as a writer about to swap
    inside, leave, seen = threading.Event(), threading.Event(), []

    def reader():
        with outputs.reading(dest):
            seen.append(read_manifest(dest).write_id)
            inside.set()
            leave.wait(30)

    t = threading.Thread(target=reader)
    t.start()
    try:
        end = time.monotonic() + 30
        while _opened(dest) < 2 and time.monotonic() < end:  # the reader has the old folder open
            time.sleep(0.005)
        assert _opened(dest) == 2
        os.rename(dest, tmp_path / ".run.hpf-pin-old")
        os.rename(staged, dest)
        shutil.rmtree(tmp_path / ".run.hpf-pin-old")
        os.close(fd)  # the swap is over
        assert inside.wait(30) and seen == [new_id]
        probe = os.open(dest, os.O_RDONLY)
        try:
            with pytest.raises(BlockingIOError):  # a writer of dest waits for the reader
                fcntl.flock(probe, fcntl.LOCK_EX | fcntl.LOCK_NB)
        finally:
            os.close(probe)
    finally:
        leave.set()
        t.join()
    assert _hidden(tmp_path) == []


def test_a_staging_folder_put_right_before_its_writer_locked_it_is_made_again(runs, tmp_path, monkeypatch):
    """Another command's recover() comes between the writer's mkdir of its staging folder and its lock on it."""
    cfg, old, new = runs
    dest = tmp_path / "run"
    write_run(dest, old, cfg, figure=False)
    real_mkdir, done = os.mkdir, []

    def mkdir(path, *args, **kw):
        real_mkdir(path, *args, **kw)
        if Path(path).name == ".run.hpf-pin-new" and not done:
            done.extend(recover(dest))

    monkeypatch.setattr(os, "mkdir", mkdir)
    write_run(dest, new, cfg, figure=False)
    assert done == ["removed .run.hpf-pin-new"]
    _complete(dest)
    assert len(read_run(dest).arrays["t"]) == 100 and _hidden(tmp_path) == []


def test_a_staging_folder_held_for_a_moment_is_still_locked_by_its_writer(runs, tmp_path, monkeypatch):
    """Another command checks the new staging folder (holds its lock for a moment) just as the writer locks it:
    the writer waits, and holds it while it writes."""
    import fcntl

    dest = tmp_path / "run"
    real_mkdir, timers = os.mkdir, []

    def mkdir(path, *args, **kw):
        real_mkdir(path, *args, **kw)
        if Path(path).name == ".run.hpf-pin-new" and not timers:
            fd = os.open(path, os.O_RDONLY)
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            timers.append(threading.Timer(0.1, os.close, (fd,)))
            timers[0].start()

    monkeypatch.setattr(os, "mkdir", mkdir)
    with replaced_folder(dest) as stage:
        timers[0].join()  # the other command has let go
        (stage.path / "a.txt").write_text("a\n")
        assert recover(dest) == [] and (stage.path / "a.txt").is_file()
    assert sorted(os.listdir(dest)) == ["a.txt", "run.json"] and _hidden(tmp_path) == []


# ------------------------------------------------------------------ the command line
def _one_error(rc: int, capfd, status: int = 2) -> str:
    err = capfd.readouterr().err
    lines = [x for x in err.splitlines() if x.startswith("hpf-pin: error:")]
    assert rc == status, err
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


def _config(folder: Path, name: str = "config.yaml", **simulation) -> Path:
    d = yaml.safe_load((CONFIGS / "paper_two_link.yaml").read_text())
    d["robot"]["urdf"] = str(TWO_LINK)
    d["simulation"].update({"duration": 0.05, "settle_time": 0.0, **simulation})
    (folder / name).write_text(yaml.safe_dump(d, sort_keys=False))
    return folder / name


@pytest.fixture
def users_folder(tmp_path):
    """A plain folder d/ (no run.json) holding the user's config.yaml, log.csv and figure.png."""
    d = tmp_path / "d"
    d.mkdir()
    _config(d)
    (d / "log.csv").write_text("t,q\n0,1\n")
    (d / "figure.png").write_bytes(b"\x89PNG the user's own figure")
    return d


def test_run_refuses_a_folder_of_the_users_files_before_running(users_folder, capfd):
    d = users_folder
    before = _bytes(d)
    line = _one_error(main(["run", str(d / "config.yaml"), "--no-figure", *FLAGS, "--out", str(d)]), capfd)
    assert line == (f"hpf-pin: error: --out: {str(d)!r} is not a folder hpf_pin wrote (it has no run.json) and "
                    "holds config.yaml, figure.png, log.csv; give a new or empty folder, or pass --overwrite to "
                    "replace it as a whole")
    assert _bytes(d) == before and _hidden(d.parent) == [] and sorted(os.listdir(d.parent)) == ["d"]


def test_overwrite_replaces_the_users_folder_as_a_whole(users_folder, capfd):
    d = users_folder
    assert main(["run", str(d / "config.yaml"), "--no-figure", *FLAGS, "--out", str(d), "--overwrite"]) == 0
    assert sorted(os.listdir(d)) == ["config.yaml", "log.npz", "metrics.json", "run.json"]
    _complete(d)
    assert (d / "log.csv").exists() is False and _hidden(d.parent) == []


def test_a_file_the_run_folder_does_not_list_is_named(tmp_path, capfd):
    cfg, out = _config(tmp_path), tmp_path / "o"
    assert main(["run", str(cfg), "--no-figure", *FLAGS, "--out", str(out)]) == 0
    first = read_manifest(out).write_id
    assert main(["run", str(cfg), "--no-figure", *FLAGS, "--out", str(out)]) == 0  # its own: replaced
    assert read_manifest(out).write_id != first
    (out / "notes.txt").write_text("my notes\n")
    (out / "mine").mkdir()
    before = _bytes(out)
    capfd.readouterr()
    line = _one_error(main(["run", str(cfg), "--no-figure", *FLAGS, "--out", str(out)]), capfd)
    assert "holds files hpf_pin did not write: mine, notes.txt; give a new or empty folder" in line
    assert _bytes(out) == before and (out / "mine").is_dir()


def test_a_failed_run_or_write_leaves_no_folder_behind(tmp_path, capfd, monkeypatch):
    from hpf_pin import runfolder
    from hpf_pin.simulation import Simulation

    cfg = _config(tmp_path)
    nested = tmp_path / "new" / "deeper" / "o"
    real_run, real_write = Simulation.run, runfolder.write_run

    def broken(self, *args, **kw):
        raise RuntimeError("a bug in the run")

    monkeypatch.setattr(Simulation, "run", broken)
    _one_error(main(["run", str(cfg), "--no-figure", *FLAGS, "--out", str(nested)]), capfd, status=1)
    assert not (tmp_path / "new").exists()  # nothing is made before the run is written
    monkeypatch.setattr(Simulation, "run", real_run)

    def failing(*args, **kw):
        with injected(Faults(4)):  # a call inside the staging folder
            return real_write(*args, **kw)

    monkeypatch.setattr(runfolder, "write_run", failing)
    line = _one_error(main(["run", str(cfg), "--no-figure", *FLAGS, "--out", str(nested)]), capfd, status=1)
    assert f"nothing was written to {nested}" in line and "injected fault" in line
    assert not (tmp_path / "new").exists()


def test_a_failed_write_names_the_file_and_keeps_the_old_run(tmp_path, capfd, monkeypatch):
    cfg, out = _config(tmp_path), tmp_path / "x"
    assert main(["run", str(cfg), "--no-figure", *FLAGS, "--csv", "--out", str(out)]) == 0
    before = _bytes(out)
    real_open = open

    def full(path, mode="r", *args, **kw):
        if Path(path).name == "log.csv":
            raise OSError(errno.EFBIG, "File too large")
        return real_open(path, mode, *args, **kw)

    monkeypatch.setattr(outputs, "open", full, raising=False)
    capfd.readouterr()
    line = _one_error(main(["run", str(cfg), "--no-figure", *FLAGS, "--csv", "--out", str(out), "--duration", "0.08"]),
                      capfd, status=1)
    assert line == f"hpf-pin: error: {out}/log.csv: cannot write (File too large); {out} is unchanged: it still " \
                   "holds the earlier run"
    assert _bytes(out) == before and _hidden(tmp_path) == []


def _limited(argv: list[str], limit: int) -> subprocess.CompletedProcess:
    """``hpf-pin ARGV`` in a process whose files may not grow past ``limit`` bytes (``ulimit -f``)."""
    def preexec():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return subprocess.run([sys.executable, "-m", "hpf_pin.cli", *argv], capture_output=True, text=True, timeout=300,
                          preexec_fn=preexec, env=dict(os.environ, PYTHONPATH=str(ROOT)))


@pytest.mark.slow
def test_two_runs_in_one_folder_under_a_file_size_limit(tmp_path, capfd):
    """The issue's case: --duration 1 --csv, then --duration 1.5 under ulimit -f 500."""
    out = tmp_path / "x"
    assert main(["run", "--duration", "1", "--csv", "--no-progress", "--out", str(out)]) == 0
    before = _bytes(out)
    p = _limited(["run", "--duration", "1.5", "--csv", "--no-progress", "--out", str(out)], 500 * 1024)
    errors = [x for x in p.stderr.splitlines() if x.startswith("hpf-pin: error:")]
    assert p.returncode == 1 and len(errors) == 1 and "Traceback" not in p.stderr, p.stderr
    assert errors[0] == (f"hpf-pin: error: {out}/log.csv: cannot write (File too large); {out} is unchanged: it "
                         "still holds the earlier run")
    assert _bytes(out) == before and _hidden(tmp_path) == []
    _complete(out)
    assert read_run(out).metrics["steps"] == 1000
    capfd.readouterr()
    assert main(["view", str(out), "--html", str(tmp_path / "page.html")]) == 0


def test_view_html_and_init_out_replace_a_file_only_with_overwrite(tmp_path, capfd):
    cfg, out = _config(tmp_path), tmp_path / "o"
    assert main(["run", str(cfg), "--no-figure", *FLAGS, "--out", str(out)]) == 0
    page, mine = tmp_path / "page.html", b"<html>the user's page</html>"
    page.write_bytes(mine)
    capfd.readouterr()
    line = _one_error(main(["view", str(out), "--html", str(page)]), capfd)
    assert line == f"hpf-pin: error: --html: {str(page)!r} exists; pass --overwrite to replace it"
    assert page.read_bytes() == mine
    assert main(["view", str(out), "--html", str(page), "--overwrite"]) == 0 and page.read_bytes() != mine
    assert main(["view", str(out), "--html", str(tmp_path / "new" / "p.html")]) == 0  # its folder made now
    capfd.readouterr()
    _one_error(main(["view", str(tmp_path / "nothing"), "--html", str(tmp_path / "new2" / "p.html")]), capfd)
    assert not (tmp_path / "new2").exists()
    yaml_file = tmp_path / "arm.yaml"
    yaml_file.write_bytes(b"# the user's config\n")
    line = _one_error(main(["init", str(TWO_LINK), "--out", str(yaml_file)]), capfd)
    assert "--overwrite" in line and yaml_file.read_bytes() == b"# the user's config\n"
    _one_error(main(["init", str(TWO_LINK), "--out", str(tmp_path / "new3" / "c.yaml"), "--ee", "nope"]), capfd)
    assert not (tmp_path / "new3").exists()


def test_view_names_a_file_changed_after_the_run(tmp_path, capfd):
    cfg, out = _config(tmp_path), tmp_path / "o"
    assert main(["run", str(cfg), "--no-figure", *FLAGS, "--out", str(out)]) == 0
    z = dict(np.load(out / "log.npz"))
    z["q"] = z["q"] + 1.0  # another run's log, readable
    np.savez_compressed(out / "log.npz", **z)
    capfd.readouterr()
    line = _one_error(main(["view", str(out), "--html", str(tmp_path / "p.html")]), capfd)
    assert f"{out}/log.npz:" in line and "after hpf_pin wrote it" in line and not (tmp_path / "p.html").exists()


def _downgrade(out: Path, version: int) -> None:
    info = json.loads((out / "run.json").read_text())
    if version == 0:
        (out / "run.json").unlink()
    else:
        info.update(format_version=1, files=["run.json"] + [e["name"] for e in info["files"]])
        info.pop("write_id"), info.pop("kind")
        (out / "run.json").write_text(json.dumps(info, indent=2))


@pytest.mark.parametrize("version", [0, 1])
def test_folders_of_format_0_and_1_still_read(runs, tmp_path, version, capfd):
    cfg, _, new = runs
    out = tmp_path / "o"
    write_run(out, new, cfg, figure=False)
    _downgrade(out, version)
    (out / "metrics.json").write_bytes((out / "metrics.json").read_bytes() + b"\n")  # no hashes to differ from
    saved = read_run(out)
    assert saved.format_version == version and len(saved.arrays["t"]) == 100
    rc = main(["run", str(_config(tmp_path)), "--no-figure", *FLAGS, "--out", str(out)])
    if version == 1:  # run.json says hpf_pin wrote it: replaced
        assert rc == 0 and read_manifest(out).format_version == 2
    else:  # no run.json: nothing says so
        assert "is not a folder hpf_pin wrote (it has no run.json)" in _one_error(rc, capfd)


def test_compare_refuses_a_folder_of_the_users_files_before_starting(users_folder, capfd):
    d = users_folder
    before = _bytes(d)
    cmp = yaml.safe_load((d / "config.yaml").read_text())
    cmp["runs"] = [{"name": "a"}, {"name": "b"}]
    (d.parent / "cmp.yaml").write_text(yaml.safe_dump(cmp))
    line = _one_error(main(["compare", str(d.parent / "cmp.yaml"), "--workers", "1", "--out", str(d)]), capfd)
    assert "is not a folder hpf_pin wrote (it has no run.json) and holds config.yaml, figure.png, log.csv" in line
    assert _bytes(d) == before and _hidden(d.parent) == []


@pytest.mark.slow
def test_a_comparison_is_written_as_a_whole_with_its_manifest(tmp_path, capfd):
    cfg = _config(tmp_path)
    cmp = yaml.safe_load(cfg.read_text())
    cmp["runs"] = [{"name": "a"}, {"name": "b", "observer": {"type": "hgo"}}]
    (tmp_path / "cmp.yaml").write_text(yaml.safe_dump(cmp))
    out, argv = tmp_path / "c", ["compare", str(tmp_path / "cmp.yaml"), "--workers", "1"]
    assert main(argv + ["--out", str(out)]) == 0
    manifest = read_manifest(out)
    verify(out, manifest)
    assert manifest.kind == "comparison" and {"comparison.json", "comparison.md", "a/log.npz", "b/run.json"} <= \
        set(manifest.files)
    assert json.loads((out / "run.json").read_text())["folders"]["a"]["write_id"] == read_manifest(out / "a").write_id
    for sub in ("a", "b"):
        _complete(out / sub)
    assert main(argv + ["--out", str(out)]) == 0 and read_manifest(out).write_id != manifest.write_id
    (out / "a" / "notes.txt").write_text("mine\n")
    before = _bytes(out)
    capfd.readouterr()
    line = _one_error(main(argv + ["--out", str(out)]), capfd)
    assert "holds a file hpf_pin did not write: a/notes.txt" in line and _bytes(out) == before
    line = _one_error(main(["run", str(cfg), *FLAGS, "--out", str(out)]), capfd)
    assert "is a comparison hpf_pin wrote, not a run" in line and _bytes(out) == before
    line = _one_error(main(["view", str(out)]), capfd)
    assert "is a comparison hpf_pin wrote, not a run" in line
    assert main(argv + ["--out", str(out), "--overwrite"]) == 0 and not (out / "a" / "notes.txt").exists()
    assert _hidden(tmp_path) == []


def test_a_write_error_crosses_processes_whole():
    """A compare worker's WriteError is pickled to the command, which names the file at its final place."""
    exc = WriteError.of(errno.EFBIG, "File too large", "x/log.npz", "x is unchanged")
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is WriteError and back.errno == errno.EFBIG and back.filename == "x/log.npz"
    assert back.strerror == "cannot write (File too large); x is unchanged" and back.reason == "File too large"
