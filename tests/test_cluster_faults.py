"""Commands whose Dask cluster breaks mid-study: the real CLI in a subprocess whose cluster this test breaks
(the embedded LocalCluster's worker processes; a ``dask scheduler`` and ``dask worker`` processes started
here), or in-process with a task that kills its worker each time it runs. And the addresses the engine
cannot use, refused at once (the fast tests here).

Losing the cluster (the scheduler, every worker) stops a sweep within the engine's bound with one
``hpf-pin: error:`` line naming what was lost and ``--resume``, exit 1, every row written kept byte for
byte, and nothing of Dask's on the terminal; ``--resume`` on a fresh cluster then completes the study,
each run once. Losing one worker costs nothing: Dask reruns its run elsewhere. A run that kills its worker
each time it runs is a failed row (KilledWorker), and the study goes on; compare stops in one line.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from hpf_pin.cli import main
from hpf_pin.engine import ALLOWED_FAILURES, NO_WORKERS_TIMEOUT
from hpf_pin.study.worker import run_task

from .conftest import CONFIGS, ROOT
from .test_bad_input import _one_line
from .test_sweep import _free_port, _listening, _stop

N = 12  # runs of about 0.5 s: a fault lands mid-study
ARGV = ["sweep", str(CONFIGS / "paper_two_link.yaml"), "--set",
        "controller.K_fp=" + ",".join(str(10 * k) for k in range(1, N + 1)), "--duration", "3", "--no-progress"]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))
SLACK = 45.0  # [s] beyond the engine's bound: the reports written, the cluster closed, on a busy machine


def _start(argv: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "hpf_pin.cli", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=ENV, start_new_session=True)


def _rows(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _wait_rows(p: subprocess.Popen, out: Path, n: int = 2, timeout: float = 180.0, name: str = "results.csv"):
    """Until the table has ``n`` rows (the study under way)."""
    end = time.monotonic() + timeout
    while len(_rows(out / name)) < n:
        assert p.poll() is None, p.communicate()[1]
        assert time.monotonic() < end, "no rows"
        time.sleep(0.05)


def _finish(p: subprocess.Popen, timeout: float) -> tuple[int, str, str]:
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        out, err = p.communicate()
        pytest.fail(f"still running after {timeout:g} s:\n{err}")
    return p.returncode, out, err


def _workers_of(p: subprocess.Popen) -> list[psutil.Process]:
    """The embedded cluster's worker processes: the CLI's children that multiprocessing spawned (not its
    resource tracker); their nannies are threads of the CLI's own event loop."""
    found = []
    with contextlib.suppress(psutil.NoSuchProcess):
        for child in psutil.Process(p.pid).children(recursive=True):
            with contextlib.suppress(psutil.NoSuchProcess):
                if "spawn_main" in " ".join(child.cmdline()):
                    found.append(child)
    return found


def _kill(procs) -> None:
    for proc in procs:
        with contextlib.suppress(psutil.NoSuchProcess):
            proc.kill()


def _lost(rc: int, err: str, words: list[str], resume: bool = True) -> str:
    """The one error line of a lost cluster, with nothing of Dask's around it."""
    assert rc == 1, err
    lines = err.strip().splitlines()
    errors = [ln for ln in lines if ln.startswith("hpf-pin: error:")]
    assert len(errors) == 1, err
    assert all(ln.startswith("hpf-pin: ") for ln in lines), err  # no log line, no traceback
    assert "Traceback" not in err and "distributed" not in err, err
    for w in words + (["--resume"] if resume else []):
        assert w in errors[0], (w, errors[0])
    return errors[0]


def _kept_then_resumed(out: Path, before: bytes) -> None:
    """The rows written before the fault are intact, and --resume on a fresh cluster runs each other run once."""
    rows = _rows(out / "results.csv")
    assert 2 <= len(rows) < N and len({r["run_id"] for r in rows}) == len(rows)
    assert all(r["status"] == "ok" for r in rows), rows
    t0 = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "hpf_pin.cli", *ARGV, "--workers", "2", "--out", str(out),
                           "--resume"], capture_output=True, text=True, env=ENV, timeout=300)
    assert done.returncode == 0, done.stderr
    print(f"resumed in {time.monotonic() - t0:.1f} s")
    assert (out / "results.csv").read_bytes().startswith(before)
    rows = _rows(out / "results.csv")
    assert len(rows) == N and len({r["run_id"] for r in rows}) == N
    assert sorted(float(r["controller.K_fp"]) for r in rows) == [10.0 * k for k in range(1, N + 1)]


# ------------------------------------------------------------------ addresses the engine cannot use
UNUSABLE = [("inproc://x", "an in-process address"), ("ws://127.0.0.1:8786", "websocket"),
            ("wss://127.0.0.1:8786", "websocket"), ("tls://127.0.0.1:8786", "TLS needs certificates"),
            ("ucx://127.0.0.1:8786", "UCX"), ("http://127.0.0.1:8786", "http:// is not an address"),
            ("tcp://127.0.0.1:99999", "not a host and port"), ("tcp://127.0.0.1:8786/x", "not a host and port"),
            ("tcp://:8786", "not a host and port"), ("a host:1", "not a host and port")]


@pytest.mark.parametrize("address, why", UNUSABLE, ids=[a for a, _ in UNUSABLE])
def test_an_address_the_engine_cannot_use_is_refused_at_once(address, why, tmp_path, capfd):
    out = tmp_path / "o"
    capfd.readouterr()
    t0 = time.perf_counter()
    _one_line(main(["sweep", str(CONFIGS / "paper_two_link.yaml"), "--set", "controller.K_fp=1,2", "--scheduler",
                    address, "--out", str(out)]), capfd, ["argument --scheduler: ", repr(address), why,
                                                          "expected tcp://host:port"])
    assert time.perf_counter() - t0 < 5 and not out.exists()


@pytest.mark.parametrize("command", [["tune", str(CONFIGS / "paper_two_link.yaml")],
                                     ["compare", str(CONFIGS / "paper_case1.yaml")]])
def test_compare_and_tune_refuse_it_too(command, tmp_path, capfd):
    capfd.readouterr()
    _one_line(main([*command, "--scheduler", "inproc://x", "--out", str(tmp_path / "o")]), capfd,
              ["argument --scheduler: 'inproc://x'"])
    assert not (tmp_path / "o").exists()


def test_an_engine_refuses_it_before_connecting():
    from hpf_pin.engine import Engine
    from hpf_pin.errors import ConfigError

    with pytest.raises(ConfigError, match="--scheduler: 'ws://h:1': the engine does not speak"):
        Engine(scheduler="ws://h:1")
    assert Engine(scheduler="127.0.0.1:9000").scheduler == "tcp://127.0.0.1:9000"
    assert Engine(scheduler="tcp://[::1]").scheduler == "tcp://[::1]:8786"  # Dask's port


# ------------------------------------------------------------------ the embedded cluster
@pytest.mark.slow
def test_every_embedded_worker_killed_stops_the_sweep_and_resume_finishes_it(tmp_path):
    out = tmp_path / "o"
    p = _start([*ARGV, "--workers", "2", "--out", str(out)])
    _wait_rows(p, out)
    t0 = time.monotonic()
    while p.poll() is None and time.monotonic() - t0 < NO_WORKERS_TIMEOUT + SLACK:  # each restarted one too
        _kill(_workers_of(p))
        time.sleep(0.02)
    rc, _, err = _finish(p, 10)
    print(f"ended {time.monotonic() - t0:.1f} s after the first kill")
    assert time.monotonic() - t0 < NO_WORKERS_TIMEOUT + SLACK
    line = _lost(rc, err, ["the embedded Dask cluster has had no worker for", f"of {N} runs", str(out)])
    assert (out / "dask.log").stat().st_size > 0  # where Dask's own account went
    assert "results.csv" in line and (out / "summary.md").is_file()
    _kept_then_resumed(out, (out / "results.csv").read_bytes())


@pytest.mark.slow
def test_one_embedded_worker_killed_costs_nothing(tmp_path):
    out = tmp_path / "o"
    p = _start([*ARGV, "--workers", "2", "--out", str(out)])
    _wait_rows(p, out)
    _kill(_workers_of(p)[:1])  # its nanny starts another; its run runs again
    rc, stdout, err = _finish(p, 240)
    assert rc == 0, err
    assert f"{N} runs in" in stdout and f"{N} ok" in stdout, stdout
    assert all(ln.startswith("hpf-pin: ") for ln in err.strip().splitlines()), err
    rows = _rows(out / "results.csv")
    assert len(rows) == N and len({r["run_id"] for r in rows}) == N


# ------------------------------------------------------------------ a scheduler and workers started here
@contextlib.contextmanager
def _cluster(tmp: Path, workers: int):
    """``dask scheduler`` and ``workers`` ``dask worker`` processes (one worker process each, each its own
    process group with its nanny): (address, scheduler, [worker]), all stopped at the end."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = str(Path(sys.executable).parent / "dask")
    procs = []
    log = open(tmp / "cluster.log", "ab")
    try:
        procs.append(subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                       "--no-dashboard"], env=ENV, cwd=tmp, stdout=log, stderr=subprocess.STDOUT,
                                      start_new_session=True))
        end = time.monotonic() + 30
        while not _listening(port):
            assert procs[0].poll() is None and time.monotonic() < end, (tmp / "cluster.log").read_text()
            time.sleep(0.1)
        for _ in range(workers):
            procs.append(subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads", "1",
                                           "--no-dashboard", "--local-directory", str(tmp / "scratch")],
                                          env=ENV, cwd=tmp, stdout=log, stderr=subprocess.STDOUT,
                                          start_new_session=True))
        yield address, procs[0], procs[1:]
    finally:
        for proc in reversed(procs):
            _stop(proc)
        log.close()


def _kill_group(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)


@pytest.mark.slow
def test_the_scheduler_killed_stops_the_sweep_and_resume_finishes_it(tmp_path):
    out = tmp_path / "o"
    with _cluster(tmp_path, 2) as (address, scheduler, _):
        p = _start([*ARGV, "--scheduler", address, "--out", str(out)])
        _wait_rows(p, out)
        _kill_group(scheduler)
        t0 = time.monotonic()
        rc, _, err = _finish(p, SLACK)
        before = (out / "results.csv").read_bytes()
    assert time.monotonic() - t0 < SLACK
    _lost(rc, err, [f"the Dask scheduler at {address} went away after", f"of {N} runs"])
    _kept_then_resumed(out, before)


@pytest.mark.slow
def test_every_worker_killed_stops_the_sweep_and_resume_finishes_it(tmp_path):
    out = tmp_path / "o"
    with _cluster(tmp_path, 1) as (address, _, workers):
        p = _start([*ARGV, "--scheduler", address, "--out", str(out)])
        _wait_rows(p, out)
        _kill_group(workers[0])  # its nanny with it: nothing brings it back
        t0 = time.monotonic()
        rc, _, err = _finish(p, NO_WORKERS_TIMEOUT + SLACK)
        before = (out / "results.csv").read_bytes()
    assert time.monotonic() - t0 < NO_WORKERS_TIMEOUT + SLACK
    _lost(rc, err, [f"the Dask cluster at {address} has had no worker for {NO_WORKERS_TIMEOUT:g} s after",
                    f"of {N} runs"])
    _kept_then_resumed(out, before)


@pytest.mark.slow
def test_every_worker_killed_stops_tune(tmp_path):
    """Its loop (ask, run, tell, in order) waits for one trial at a time: that wait is watched too."""
    out = tmp_path / "o"
    with _cluster(tmp_path, 1) as (address, _, workers):
        p = _start(["tune", str(CONFIGS / "paper_two_link.yaml"), "--trials", "40", "--duration", "3", "--scheduler",
                    address, "--no-progress", "--out", str(out)])
        _wait_rows(p, out, name="trials.csv")
        _kill_group(workers[0])
        rc, _, err = _finish(p, NO_WORKERS_TIMEOUT + SLACK)
    line = _lost(rc, err, [f"the Dask cluster at {address} has had no worker for {NO_WORKERS_TIMEOUT:g} s after",
                           "of 40 trials", str(out / "trials.csv")])
    trials = _rows(out / "trials.csv")
    assert f"after {len(trials)} of 40" in line
    assert 2 <= len(trials) < 40 and len({t["number"] for t in trials}) == len(trials)
    assert all(t["status"] == "ok" for t in trials) and (out / "report.md").is_file()


@pytest.mark.slow
def test_one_of_two_workers_killed_costs_nothing(tmp_path):
    out = tmp_path / "o"
    with _cluster(tmp_path, 2) as (address, _, workers):
        p = _start([*ARGV, "--scheduler", address, "--out", str(out)])
        _wait_rows(p, out)
        _kill_group(workers[0])
        rc, stdout, err = _finish(p, 240)
    assert rc == 0, err
    assert f"{N} runs in" in stdout and f"{N} ok" in stdout, stdout
    rows = _rows(out / "results.csv")
    assert len(rows) == N and len({r["run_id"] for r in rows}) == N


@pytest.mark.slow
def test_the_scheduler_killed_stops_compare_and_keeps_the_finished_runs(tmp_path):
    out = tmp_path / "o"
    with _cluster(tmp_path, 1) as (address, scheduler, _):
        p = _start(["compare", str(CONFIGS / "paper_case1.yaml"), "--duration", "8", "--scheduler", address,
                    "--out", str(out)])
        head = []
        for line in p.stderr:  # one run at a time (one worker): the first is done, the second under way
            head.append(line)
            if line.endswith(": done\n"):
                break
        first = head[-1].split(": ")[1]
        _kill_group(scheduler)
        rc, _, err = _finish(p, SLACK)
    err = "".join(head) + err
    assert rc == 1, err
    lines = err.strip().splitlines()
    assert all(ln.startswith("hpf-pin: ") for ln in lines) and "Traceback" not in err, err
    assert [ln for ln in lines if ln.startswith("hpf-pin: error:")] == [
        f"hpf-pin: error: the Dask scheduler at {address} went away after 1 of 3 runs; those that finished "
        f"({first}) are in {out} and its comparison.json; run the comparison again for the whole of it"], err
    assert sorted(p.name for p in (out / first).iterdir()) == ["config.yaml", "log.npz", "metrics.json", "run.json"]


# ------------------------------------------------------------------ a run that kills its worker
POISON = "hpf-pin test: this run kills its worker process"


def _poisoned(task, *args):
    """run_task, except that point 1 (sweep) or trial 1 (tune) kills its worker process, as a crash in a
    compiled library would, every time it runs."""
    if task.point == 1:
        print(POISON, file=sys.stderr, flush=True)
        os._exit(70)
    return run_task(task, *args)


def _output(rc: int, capfd) -> str:
    _, err = capfd.readouterr()
    assert rc == 0, err
    assert all(ln.startswith("hpf-pin: ") for ln in err.strip().splitlines()), err  # Dask's account in dask.log
    assert POISON not in err
    return err


KILLED = f"worker died {ALLOWED_FAILURES + 1} times running it (KilledWorker)"


@pytest.mark.slow
def test_a_run_that_kills_its_worker_is_a_failed_row(tmp_path, monkeypatch, capfd):
    monkeypatch.setattr("hpf_pin.study.sweep.run_task", _poisoned)  # the workers import it from this module
    out = tmp_path / "o"
    capfd.readouterr()
    rc = main(["sweep", str(CONFIGS / "paper_two_link.yaml"), "--set", "controller.K_fp=50,100,150", "--duration",
               "1", "--workers", "2", "--no-progress", "--out", str(out)])
    _output(rc, capfd)
    rows = {int(r["point"]): r for r in _rows(out / "results.csv")}
    assert sorted(rows) == [0, 1, 2]
    assert rows[1]["status"] == "failed" and rows[1]["error"] == KILLED, rows[1]
    assert rows[0]["status"] == rows[2]["status"] == "ok"
    assert (out / "dask.log").read_text().count(POISON) == ALLOWED_FAILURES + 1  # each worker's own stderr


@pytest.mark.slow
def test_a_trial_that_kills_its_worker_is_a_failed_trial(tmp_path, monkeypatch, capfd):
    monkeypatch.setattr("hpf_pin.study.tune.run_task", _poisoned)
    out = tmp_path / "o"
    capfd.readouterr()
    rc = main(["tune", str(CONFIGS / "paper_two_link.yaml"), "--trials", "3", "--duration", "1", "--workers", "2",
               "--no-progress", "--out", str(out)])
    _output(rc, capfd)
    trials = {int(r["number"]): r for r in _rows(out / "trials.csv")}
    assert sorted(trials) == [0, 1, 2]
    assert trials[1]["status"] == "failed" and trials[1]["error"] == KILLED, trials[1]
    assert trials[0]["status"] == trials[2]["status"] == "ok"


def _poisoned_run(cfg, out_dir: str, stop=None):
    """compare's task, except that run HGO+NNBRHFPC kills its worker process every time it runs."""
    from hpf_pin.compare import _run_one

    if cfg.name == "HGO+NNBRHFPC":
        print(POISON, file=sys.stderr, flush=True)
        os._exit(70)
    return _run_one(cfg, out_dir, stop)


@pytest.mark.slow
def test_a_compare_run_that_kills_its_worker_fails_compare_in_one_line_after_the_others(tmp_path, monkeypatch, capfd):
    monkeypatch.setattr("hpf_pin.compare._run_one", _poisoned_run)
    out = tmp_path / "o"
    capfd.readouterr()
    rc = main(["compare", str(CONFIGS / "paper_case1.yaml"), "--duration", "1", "--workers", "2", "--out", str(out)])
    err = capfd.readouterr()[1]
    _lost(rc, err, [f"run 'HGO+NNBRHFPC': {KILLED}; the 2 runs that finished are in {out} and its comparison.json"],
          resume=False)
    assert POISON not in err
    for name in ("HGO+IHPFC", "NNO+HPFTC"):  # the others ran on
        assert (out / name / "metrics.json").is_file() and (out / name / "log.npz").is_file()
    assert {e["name"] for e in json.loads((out / "comparison.json").read_text())} == {"HGO+IHPFC", "NNO+HPFTC"}
