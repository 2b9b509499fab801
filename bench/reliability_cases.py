"""Reliability cases: what ``hpf-pin`` does when used carelessly or with hostile input.

Each case runs the command line as a user would, ``python -m hpf_pin.cli ...`` in a
subprocess (the environment passed through, PYTHONPATH made absolute, so that a checkout
can be tested), in a fresh temporary folder of its own, with a timeout per case (a hang
is reported as ``timeout after N s``; the command's whole process group is then killed).
The cases: a run folder replaced under ``ulimit -f 500``, a user's own files in an
``--out`` folder, a study written over another, two ``--resume`` of one sweep at once, an
external Dask scheduler or worker killed mid-sweep, addresses and numbers a run cannot
use, tables and configs that are not what they seem, folders left after a refusal, a
million-run grid and a repeated ``--set`` field. Nothing is asserted: it prints what
happened, as a markdown table::

    case | command | exit | time [s] | stderr | first stderr line | data check

``stderr`` counts the lines, the ``hpf-pin: error:`` lines and the tracebacks; the first
stderr line is the first one that is not hpf_pin's own warning or start note
(``hpf-pin: warning: ...``, ``hpf-pin: running ...``, ``hpf-pin: sweep ...``), cut at 140
characters; the data check says whether the files there before survived byte for byte,
or what the folder holds afterwards. The cluster cases start their own scheduler and
worker (``python -m distributed.cli.dask_scheduler`` / ``dask_worker``) on a free port::

    PYTHONPATH=$PWD .venv/bin/python bench/reliability_cases.py [--only SUBSTRING]... [--skip-cluster]
        [--timeout S] [--keep]

``--keep`` leaves the temporary folders (their path is printed) for a look afterwards.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import os
import resource
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "configs" / "paper_two_link.yaml"
QUICK = ["--duration", "0.3", "--no-progress"]  # every run short
NOTES = ("hpf-pin: warning:", "hpf-pin: running ", "hpf-pin: sweep ", "hpf-pin: tune ", "hpf-pin: comparing ",
         "hpf-pin: meshcat server;")  # hpf_pin's own warnings and start notes, not the case's outcome
WIDTH = 140  # characters of the first stderr line shown


# ------------------------------------------------------------------ running the CLI
@dataclass
class Result:
    """One finished command: its exit status (None after a timeout), time and output."""

    argv: list
    rc: Optional[int]
    elapsed: float
    stdout: str
    stderr: str
    timeout: Optional[float] = None  # [s] the timeout it hit, if it did
    leftover: bool = False  # processes of its group still running after it exited (then killed)

    @property
    def exit(self) -> str:
        return f"timeout after {self.timeout:g} s" if self.timeout is not None else str(self.rc)

    def first_line(self) -> str:
        lines = [ln for ln in self.stderr.splitlines() if ln.strip()]
        own = [ln for ln in lines if not ln.startswith(NOTES)]
        line = own[0] if own else (f"(notes only) {lines[0]}" if lines else "(none)")
        return line if len(line) <= WIDTH else line[:WIDTH - 1] + "…"

    def stderr_summary(self) -> str:
        lines = self.stderr.splitlines()
        errors = sum(ln.startswith("hpf-pin: error:") for ln in lines)
        tracebacks = self.stderr.count("Traceback (most recent call last)")
        text = f"{_count(len(lines), 'line')}, {_count(errors, 'error')}"
        return text + (f", {_count(tracebacks, 'traceback')}" if tracebacks else "")


def _count(n: int, word: str) -> str:
    return f"{n} {word}{'s' * (n != 1)}"


class Runner:
    """Starts ``python -m hpf_pin.cli`` in a folder, output to files under ``logs`` (no pipe can fill)."""

    def __init__(self, logs: Path, timeout: float):
        self.logs, self.timeout, self.count = logs, timeout, 0
        self.env = dict(os.environ)
        paths = [str(Path(p).resolve()) for p in self.env.get("PYTHONPATH", "").split(os.pathsep) if p]
        if paths:
            self.env["PYTHONPATH"] = os.pathsep.join(paths)  # the case runs in another folder

    def start(self, cwd: Path, args: list, preexec: Optional[Callable] = None, module: str = "hpf_pin.cli"):
        self.count += 1
        out, err = self.logs / f"{self.count:03d}.out", self.logs / f"{self.count:03d}.err"
        argv = [sys.executable, "-m", module, *map(str, args)]
        with open(out, "wb") as fo, open(err, "wb") as fe:
            proc = subprocess.Popen(argv, cwd=cwd, env=self.env, stdin=subprocess.DEVNULL, stdout=fo, stderr=fe,
                                    start_new_session=True, preexec_fn=preexec)
        proc.hpf = (argv, out, err, time.perf_counter())
        return proc

    def finish(self, proc, timeout: Optional[float] = None) -> Result:
        """Wait for ``proc`` (its timeout counted from its start); kill its process group on a timeout."""
        argv, out, err, t0 = proc.hpf
        limit = self.timeout if timeout is None else timeout
        hit = None
        try:
            proc.wait(timeout=max(0.0, limit - (time.perf_counter() - t0)))
        except subprocess.TimeoutExpired:
            hit = limit
            _kill_group(proc.pid)
            proc.wait()
        elapsed = time.perf_counter() - t0
        leftover = hit is None and _lingers(proc.pid, grace=5.0) and _kill_group(proc.pid)
        return Result(argv, proc.returncode, elapsed, _text(out), _text(err), hit, leftover)

    def run(self, cwd: Path, args: list, timeout: Optional[float] = None, **kw) -> Result:
        return self.finish(self.start(cwd, args, **kw), timeout)


def _text(path: Path) -> str:
    return path.read_bytes().decode("utf-8", "replace")


def _lingers(pgid: int, grace: float) -> bool:
    """Whether process group ``pgid`` still has a process ``grace`` seconds after its leader exited."""
    t0 = time.perf_counter()
    while True:
        try:
            os.killpg(pgid, 0)
        except (ProcessLookupError, PermissionError):
            return False
        if time.perf_counter() - t0 > grace:
            return True
        time.sleep(0.1)


def _kill_group(pgid: int) -> bool:
    """SIGKILL the process group ``pgid`` (one this script started); whether it still had a process."""
    try:
        os.killpg(pgid, signal.SIGKILL)
        return True
    except (ProcessLookupError, PermissionError):
        return False


def file_size_limit(blocks: int) -> Callable[[], None]:
    """A preexec_fn doing ``ulimit -f BLOCKS`` (bash's 1024-byte blocks), SIGXFSZ ignored."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (blocks * 1024, blocks * 1024))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)

    return limit


# ------------------------------------------------------------------ looking at folders
def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def snapshot(folder: Path) -> dict[str, str]:
    """{relative path: sha256 or 'dir'} of everything under ``folder``."""
    out = {}
    for p in sorted(folder.rglob("*")):
        out[str(p.relative_to(folder))] = "dir" if p.is_dir() else digest(p)
    return out


def survived(folder: Path, before: dict[str, str]) -> str:
    """Which of the files ``before`` are still there with the same bytes."""
    now = snapshot(folder)
    words = []
    for name, h in before.items():
        state = "kept" if now.get(name) == h else ("deleted" if name not in now else "changed")
        words.append(f"{name} {state}")
    return ", ".join(words)


def folder_state(path: Path) -> str:
    """What ``path`` is after a command: absent, an empty folder, or a folder with N entries."""
    if not path.exists():
        return f"{path.name}/ absent"
    if not path.is_dir():
        return f"{path.name} is a file"
    entries = list(path.rglob("*"))
    files = [p for p in entries if not p.is_dir()]
    if files:
        return f"{path.name}/ holds {_count(len(files), 'file')}"
    deepest = max((p for p in entries), key=lambda p: len(p.parts), default=path)
    return f"{deepest.relative_to(path.parent)}/ left empty"


def table_rows(path: Path) -> tuple[int, int, list[dict]]:
    """(data rows, unique run_ids, rows) of a results.csv read leniently."""
    if not path.is_file():
        return 0, 0, []
    text = path.read_bytes().decode("utf-8", "replace")
    rows = list(csv.reader(io.StringIO(text, newline="")))
    if not rows:
        return 0, 0, []
    head, body = rows[0], [r for r in rows[1:] if r]
    dicts = [dict(zip(head, r)) for r in body]
    ids = {d.get("run_id") for d in dicts if d.get("run_id")}
    return len(body), len(ids), dicts


def write(path: Path, text: str | bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    (path.write_bytes if isinstance(text, bytes) else path.write_text)(text)
    return path


def scenario(folder: Path, name: str, extra: str = "") -> Path:
    """A user's config: the paper preset by ``extends:``, then ``extra`` YAML."""
    return write(folder / name, f"extends: {PAPER}\n{extra}")


def gains(n: int) -> str:
    """``n`` distinct K_fp values, comma-separated (one run each)."""
    return ",".join(f"{80 + 40 * k / max(1, n - 1):.4f}" for k in range(n))


def sweep(cfg, out, *extra) -> list:
    return ["sweep", cfg, *extra, *QUICK, "--out", out]


# ------------------------------------------------------------------ the cases: run folders and studies
def case_two_runs(r: Runner, d: Path):
    first = r.run(d, ["run", PAPER, "--duration", "1", "--csv", "--no-progress", "--out", "x"])
    if first.rc != 0:
        return first, f"setup run exit {first.rc}: {first.first_line()}"
    res = r.run(d, ["run", PAPER, "--duration", "1.5", "--csv", "--no-progress", "--out", "x"],
                preexec=file_size_limit(500))
    view = r.run(d, ["view", "x", "--html", "replay.html"], timeout=60)
    return res, f"{run_folder_steps(d / 'x')}; `view x --html`: exit {view.exit}"


def run_folder_steps(x: Path) -> str:
    """The number of periods each file of run folder ``x`` describes."""
    import numpy as np
    import yaml

    seen = {}
    with np.load(x / "log.npz") as z:
        seen["log.npz"] = len(z["t"])
    seen["metrics.json"] = json.loads((x / "metrics.json").read_text())["steps"]
    sim = yaml.safe_load((x / "config.yaml").read_text())["simulation"]
    seen["config.yaml"] = int(round(float(sim["duration"]) / float(sim["dt"])))
    if (x / "log.csv").exists():
        seen["log.csv"] = sum(1 for _ in open(x / "log.csv")) - 1
    verdict = "one run" if len(set(seen.values())) == 1 else "MIXED"
    return f"{verdict}: " + ", ".join(f"{k} {v}" for k, v in seen.items()) + " periods"


def case_user_folder(r: Runner, d: Path):
    u = d / "d"
    scenario(u, "config.yaml", "simulation: {duration: 0.3, settle_time: 0.1}\n")
    write(u / "log.csv", "my,own,data\n1,2,3\n")
    write(u / "figure.png", b"\x89PNG\r\n\x1a\n my own figure")
    before = snapshot(u)
    res = r.run(d, ["run", "d/config.yaml", "--no-figure", "--no-progress", "--out", "d"])
    return res, survived(u, before)


def _tune(out, *extra) -> list:
    return ["tune", PAPER, "--workers", "1", *QUICK, "--out", out, *extra]


def case_tune_into_tune(r: Runner, d: Path):
    first = r.run(d, _tune("t", "--trials", "2"))
    if first.rc != 0:
        return first, f"setup tune exit {first.rc}: {first.first_line()}"
    before = snapshot(d / "t")
    res = r.run(d, _tune("t", "--trials", "3", "--seed", "1"))
    return res, survived(d / "t", before)


def _user_study_files(folder: Path) -> dict:
    write(folder / "summary.md", "# my summary\n")
    write(folder / "figure.png", b"\x89PNG\r\n\x1a\n my figure")
    write(folder / "report.md", "# my report\n")
    return snapshot(folder)


def case_sweep_over_user_files(r: Runner, d: Path):
    before = _user_study_files(d / "s")
    res = r.run(d, sweep(PAPER, "s", "--set", "controller.K_fp=90,110", "--workers", "1"))
    return res, survived(d / "s", before)


def case_tune_over_user_files(r: Runner, d: Path):
    before = _user_study_files(d / "t")
    res = r.run(d, _tune("t", "--trials", "2"))
    return res, survived(d / "t", before)


def case_two_resumes(r: Runner, d: Path):
    first = r.run(d, sweep(PAPER, "s", "--set", "controller.K_fp=90,110", "--workers", "1"))
    if first.rc != 0:
        return first, f"setup sweep exit {first.rc}: {first.first_line()}"
    args = sweep(PAPER, "s", "--set", "controller.K_fp=90,94,98,102,106,110", "--workers", "1", "--resume")
    procs = [r.start(d, args), r.start(d, args)]
    a, b = (r.finish(p) for p in procs)
    n, ids, _ = table_rows(d / "s" / "results.csv")
    both = Result(a.argv, a.rc, max(a.elapsed, b.elapsed), a.stdout, a.stderr, a.timeout)
    return (both, a, b), f"results.csv: {n} rows, {ids} unique run_ids (6 runs in the study)"


# ------------------------------------------------------------------ the cases: the cluster
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """A ``dask scheduler`` and one ``dask worker`` (1 thread), each in its own process group."""

    def __init__(self, r: Runner, d: Path):
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.scheduler = r.start(d, ["--host", "127.0.0.1", "--port", self.port, "--no-dashboard"],
                                 module="distributed.cli.dask_scheduler")
        self.worker = r.start(d, [self.address, "--nthreads", "1", "--no-dashboard"],
                              module="distributed.cli.dask_worker")
        self.runner = r

    def wait_ready(self, limit: float = 60.0) -> bool:
        """Whether the worker registered with the scheduler within ``limit`` seconds (from its log)."""
        err = self.worker.hpf[2]
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < limit:
            if "Registered to" in err.read_text(errors="replace"):
                return True
            if self.worker.poll() is not None or self.scheduler.poll() is not None:
                return False
            time.sleep(0.2)
        return False

    def close(self) -> None:
        for p in (self.worker, self.scheduler):
            _kill_group(p.pid)
            p.wait()


def wait_rows(path: Path, rows: int, limit: float) -> tuple[int, float]:
    """Poll results.csv until it has ``rows`` data rows or ``limit`` seconds pass: (rows, seconds)."""
    t0 = time.perf_counter()
    n = 0
    while time.perf_counter() - t0 < limit:
        n = table_rows(path)[0]
        if n >= rows:
            break
        time.sleep(0.2)
    return n, time.perf_counter() - t0


def _kill_mid_sweep(r: Runner, d: Path, victim: str):
    cluster = Cluster(r, d)
    try:
        if not cluster.wait_ready():
            return None, "setup: the Dask worker did not register within 60 s"
        proc = r.start(d, ["sweep", PAPER, "--set", f"controller.K_fp={gains(40)}", "--duration", "0.5",
                           "--no-progress", "--scheduler", cluster.address, "--out", "s"])
        seen, after = wait_rows(d / "s" / "results.csv", 3, 60)
        target = cluster.scheduler if victim == "scheduler" else cluster.worker
        _kill_group(target.pid)
        res = r.finish(proc)
    finally:
        cluster.close()
    n, ids, _ = table_rows(d / "s" / "results.csv")
    return res, f"{victim} killed {after:.1f} s in, at {seen} rows; afterwards {n} rows ({ids} unique) of 40"


def case_kill_scheduler(r: Runner, d: Path):
    return _kill_mid_sweep(r, d, "scheduler")


def case_kill_worker(r: Runner, d: Path):
    return _kill_mid_sweep(r, d, "worker")


def case_inproc(r: Runner, d: Path):
    res = r.run(d, sweep(PAPER, "s", "--set", "controller.K_fp=90", "--scheduler", "inproc://x"))
    return res, folder_state(d / "s")


# ------------------------------------------------------------------ the cases: bad input
BIG = "1" + "0" * 4999  # a 5000-digit integer


def case_big_int_set(r: Runner, d: Path):
    res = r.run(d, sweep(PAPER, "s", "--set", f"controller.K_fp={BIG}", "--workers", "1"))
    return res, folder_state(d / "s")


def case_big_int_config(r: Runner, d: Path):
    cfg = scenario(d, "big.yaml", f"controller: {{K_fp: {BIG}}}\n")
    res = r.run(d, ["run", cfg.name, *QUICK, "--out", "o"])
    return res, folder_state(d / "o")


def _damaged_table(r: Runner, d: Path, damage: Callable[[Path], None]):
    args = sweep(PAPER, "s", "--set", "controller.K_fp=90,100,110", "--workers", "1")
    first = r.run(d, args)
    if first.rc != 0:
        return first, f"setup sweep exit {first.rc}: {first.first_line()}"
    damage(d / "s" / "results.csv")
    before = snapshot(d / "s")
    res = r.run(d, args + ["--resume"])
    n, ids, _ = table_rows(d / "s" / "results.csv")
    tally = f"; results.csv now {n} rows, {ids} unique run_ids" if ids else ""
    return res, survived(d / "s", {k: v for k, v in before.items() if not k.startswith("runs")}) + tally


def case_resume_garbage(r: Runner, d: Path):
    return _damaged_table(r, d, lambda p: p.write_bytes(b"\xff\xfe\x00\x81garbage\xc3\x28\n" * 20))


def _short_row(path: Path) -> None:
    lines = path.read_text().splitlines(keepends=True)
    lines[1] = ",".join(lines[1].split(",")[:3]) + "\n"  # the first data row, cut to 3 cells
    path.write_text("".join(lines))


def case_resume_short_row(r: Runner, d: Path):
    return _damaged_table(r, d, _short_row)


def _folder_for_table(path: Path) -> None:
    path.unlink()
    path.mkdir()


def case_resume_folder(r: Runner, d: Path):
    return _damaged_table(r, d, _folder_for_table)


def case_kfp_sweep(r: Runner, d: Path):
    res = r.run(d, sweep(PAPER, "s", "--set", "controller.K_fp=1e308", "--workers", "1"))
    _, _, rows = table_rows(d / "s" / "results.csv")
    if not rows:
        return res, "no row"
    row = rows[0]
    why = (row.get("error") or row.get("diverged") or "")[:70]
    return res, f"row status {row.get('status')!r}: {why}"


def case_kfp_run(r: Runner, d: Path):
    cfg = scenario(d, "kfp.yaml", "controller: {K_fp: 1.0e+308}\n")
    res = r.run(d, ["run", cfg.name, *QUICK, "--no-figure", "--out", "o"])
    state = folder_state(d / "o")
    shutil.rmtree(d / "o", ignore_errors=True)
    unchecked = r.run(d, ["run", cfg.name, *QUICK, "--no-figure", "--no-check", "--out", "o"])
    return (res, res, unchecked), f"{state} / with --no-check: {folder_state(d / 'o')}"


def case_serve_host(r: Runner, d: Path):
    res = r.run(d, ["serve", "--host", "not a host!"], timeout=30)
    ports = sum("in use" in ln for ln in res.stderr.splitlines())
    return res, f"{ports} lines saying a port is in use"


def case_urdf_loop(r: Runner, d: Path):
    os.symlink("loop.urdf", d / "loop.urdf")
    cfg = scenario(d, "loop.yaml", "robot: {urdf: loop.urdf}\n")
    res = r.run(d, ["run", cfg.name, *QUICK, "--out", "o"])
    return res, folder_state(d / "o")


def case_q0(r: Runner, d: Path):
    cfg = scenario(d, "q0.yaml", "robot: {q0: [1e308, 0]}\n")
    res = r.run(d, ["run", cfg.name, *QUICK, "--out", "o"])
    return res, folder_state(d / "o")


def case_config_fifo(r: Runner, d: Path):
    os.mkfifo(d / "fifo.yaml")
    res = r.run(d, ["run", "fifo.yaml", *QUICK, "--out", "o"], timeout=30)
    return res, folder_state(d / "o")


def case_config_folder(r: Runner, d: Path):
    (d / "folder.yaml").mkdir()
    res = r.run(d, ["run", "folder.yaml", *QUICK, "--out", "o"])
    return res, folder_state(d / "o")


def case_extends_chain(r: Runner, d: Path):
    depth = 1000
    for k in range(depth):
        base = f"c{k + 1:04d}.yaml" if k + 1 < depth else str(PAPER)
        write(d / f"c{k:04d}.yaml", f"extends: {base}\n")
    res = r.run(d, ["run", "c0000.yaml", *QUICK, "--out", "o"])
    return res, folder_state(d / "o")


# ------------------------------------------------------------------ the cases: leftovers and sizes
def case_leftover_view(r: Runner, d: Path):
    first = r.run(d, ["run", PAPER, *QUICK, "--no-figure", "--out", "x"])
    if first.rc != 0:
        return first, f"setup run exit {first.rc}: {first.first_line()}"
    res = r.run(d, ["view", "x", "--html", "new/sub/page.html", "--zmq-url", "tcp://127.0.0.1:1"])
    return res, folder_state(d / "new")


def case_leftover_scheduler(r: Runner, d: Path):
    res = r.run(d, sweep(PAPER, "s", "--set", "controller.K_fp=90", "--scheduler", "foo://x"))
    return res, folder_state(d / "s")


def case_leftover_nested(r: Runner, d: Path):
    res = r.run(d, sweep(PAPER, "new/sub/s", "--set", "controller.K_fp=90", "--scheduler",
                         f"tcp://127.0.0.1:{free_port()}"))
    return res, folder_state(d / "new")


def case_million(r: Runner, d: Path):
    grid = ",".join(str(10 + k) for k in range(100))
    args = sweep(PAPER, "s", "--set", f"controller.K_fp={grid}", "--set", f"controller.K_pp={grid}",
                 "--set", f"controller.K_d={grid}", "--workers", "1")
    res = r.run(d, args, timeout=30)
    started = "1000000 runs" in res.stderr or "1e+06 runs" in res.stderr
    n, _, _ = table_rows(d / "s" / "results.csv")
    return res, (f"start line ('sweep ...: 1000000 runs') printed: {'yes' if started else 'no'}; "
                 f"{folder_state(d / 's')}; {n} rows in results.csv")


def case_repeated_set(r: Runner, d: Path):
    res = r.run(d, sweep(PAPER, "s", "--set", "controller.K_fp=90", "--set", "controller.K_fp=110",
                         "--workers", "1"))
    _, _, rows = table_rows(d / "s" / "results.csv")
    values = sorted({row.get("controller.K_fp") for row in rows})
    return res, f"{len(rows)} rows, controller.K_fp in {values}" if rows else folder_state(d / "s")


# ------------------------------------------------------------------ the list and the table
@dataclass
class Case:
    name: str
    command: str  # the command under test, short
    fn: Callable
    cluster: bool = False


CASES = [
    Case("run folder, two runs (ulimit -f 500)", "run --duration 1 --csv --out x; then 1.5 under ulimit -f 500",
         case_two_runs),
    Case("user's folder as run --out", "run d/config.yaml --no-figure --out d (d/ holds log.csv, figure.png)",
         case_user_folder),
    Case("tune into an earlier tune", "tune --trials 2 --out t; tune --trials 3 --seed 1 --out t",
         case_tune_into_tune),
    Case("sweep over user's files", "sweep --set K_fp=90,110 --out s (s/ holds summary.md, figure.png, report.md)",
         case_sweep_over_user_files),
    Case("tune over user's files", "tune --trials 2 --out t (t/ holds summary.md, figure.png, report.md)",
         case_tune_over_user_files),
    Case("two --resume at once", "sweep K_fp=2 values; then 2 x sweep K_fp=6 values --resume together",
         case_two_resumes),
    Case("cluster: kill scheduler", "sweep 40 runs --scheduler tcp://...; SIGKILL the scheduler", case_kill_scheduler,
         cluster=True),
    Case("cluster: kill only worker", "sweep 40 runs --scheduler tcp://...; SIGKILL the worker", case_kill_worker,
         cluster=True),
    Case("--scheduler inproc://x", "sweep --set K_fp=90 --scheduler inproc://x --out s", case_inproc),
    Case("5000-digit int in --set", "sweep --set controller.K_fp=<5000 digits>", case_big_int_set),
    Case("5000-digit int in a config", "run big.yaml (controller.K_fp: <5000 digits>)", case_big_int_config),
    Case("resume: garbage bytes", "sweep ... --resume (results.csv: non-UTF-8 bytes)", case_resume_garbage),
    Case("resume: a short row", "sweep ... --resume (results.csv row 1 cut to 3 cells)", case_resume_short_row),
    Case("resume: folder for table", "sweep ... --resume (results.csv is a folder)", case_resume_folder),
    Case("K_fp=1e308 in a sweep", "sweep --set controller.K_fp=1e308", case_kfp_sweep),
    Case("K_fp=1e308 in run", "run kfp.yaml (controller.K_fp: 1.0e+308) / the same with --no-check", case_kfp_run),
    Case("serve --host 'not a host!'", "serve --host 'not a host!' (timeout 30 s)", case_serve_host),
    Case("URDF symlink loop", "run loop.yaml (robot.urdf: loop.urdf -> loop.urdf)", case_urdf_loop),
    Case("q0 = [1e308, 0]", "run q0.yaml (robot.q0: [1e308, 0])", case_q0),
    Case("config is a FIFO", "run fifo.yaml (a named pipe)", case_config_fifo),
    Case("config is a folder", "run folder.yaml (a folder)", case_config_folder),
    Case("1000-deep extends: chain", "run c0000.yaml (c0000 extends c0001 ... c0999 extends the preset)",
         case_extends_chain),
    Case("leftover: view --zmq-url", "view x --html new/sub/page.html --zmq-url tcp://127.0.0.1:1",
         case_leftover_view),
    Case("leftover: bad --scheduler", "sweep --scheduler foo://x --out s", case_leftover_scheduler),
    Case("leftover: nested --out", "sweep --scheduler tcp://127.0.0.1:<closed> --out new/sub/s",
         case_leftover_nested),
    Case("million-run grid", "sweep --set K_fp=100 values --set K_pp=100 --set K_d=100 (timeout 30 s)",
         case_million),
    Case("repeated --set FIELD", "sweep --set controller.K_fp=90 --set controller.K_fp=110", case_repeated_set),
]


def cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def row_of(case: Case, outcome, check: str) -> str:
    results = outcome if isinstance(outcome, tuple) else (outcome,)
    main, parts = results[0], results[1:] or results
    if main is None:
        return f"| {case.name} | `{case.command}` | - | - | - | - | {cell(check)} |"
    exits = " / ".join(p.exit for p in parts)
    first = " / ".join(p.first_line() for p in parts)
    summary = " / ".join(p.stderr_summary() for p in parts)
    for p in parts:
        errors = [ln for ln in p.stderr.splitlines() if ln.startswith("hpf-pin: error:")]
        if errors and not p.first_line().startswith("hpf-pin: error:"):
            check += f"; its error line: {errors[0][:WIDTH]}"
    if any(p.leftover for p in parts):
        check += "; processes of the command were still running after it exited (killed)"
    return (f"| {cell(case.name)} | `{cell(case.command)}` | {cell(exits)} | {main.elapsed:.1f} | {cell(summary)} | "
            f"{cell(first)} | {cell(check)} |")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--only", action="append", metavar="SUBSTRING", help="run the cases whose name holds it")
    p.add_argument("--skip-cluster", action="store_true", help="skip the cases that start a Dask scheduler")
    p.add_argument("--timeout", type=float, default=120.0, help="seconds per command (default 120)")
    p.add_argument("--keep", action="store_true", help="keep the temporary folders")
    args = p.parse_args(argv)
    cases = [c for c in CASES if not (args.skip_cluster and c.cluster)
             and (not args.only or any(s.lower() in c.name.lower() for s in args.only))]
    base = Path(tempfile.mkdtemp(prefix="hpf-pin-reliability-"))
    runner = Runner(base / "logs", args.timeout)
    (base / "logs").mkdir()
    print("| case | command | exit | time [s] | stderr | first stderr line | data check |")
    print("|---|---|---|---|---|---|---|")
    t0 = time.perf_counter()
    try:
        for k, case in enumerate(cases):
            folder = base / f"case{k:02d}"
            folder.mkdir()
            t = time.perf_counter()
            try:
                outcome, check = case.fn(runner, folder)
            except Exception as exc:  # the case's own setup broke: say so, go on
                outcome, check = None, f"case setup failed: {type(exc).__name__}: {exc}"
            print(row_of(case, outcome, check), flush=True)
            print(f"reliability_cases: {case.name}: {time.perf_counter() - t:.1f} s", file=sys.stderr, flush=True)
    finally:
        if args.keep:
            print(f"reliability_cases: folders kept in {base}", file=sys.stderr)
        else:
            shutil.rmtree(base, ignore_errors=True)
    print(f"\n{len(cases)} cases in {time.perf_counter() - t0:.0f} s ({sys.executable}; "
          f"PYTHONPATH={runner.env.get('PYTHONPATH', '')})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
