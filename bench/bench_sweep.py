"""Benchmark: throughput of the Dask engine of ``hpf-pin sweep``, 1 worker against 2.

A fixed set of runs (the paper two-link preset, ``controller.K_fp`` spread over the runs so
each is its own config) goes through the sweep's worker function on an embedded
LocalCluster of 1 process, then of 2, each in its own fresh Engine. Each worker first does
one untimed run (imports, numba cache loading); its time is reported as the cold start.
Prints runs/s for each, the speed-up (PASS at >= --min-speedup, else FAIL and exit 1), and
Dask's per-run overhead against the run itself::

    overhead per run = elapsed x workers / runs - mean(wall_time_s measured on the workers)

    .venv/bin/python bench/bench_sweep.py [--runs N] [--duration S] [--min-speedup X] [--json FILE]

``--json FILE`` also writes one record per worker count: workers, runs, elapsed_s,
runs_per_s, run_s (the mean worker-measured run), overhead_ms, overhead_fraction,
cold_s, and the speed-up.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "configs" / "paper_two_link.yaml"


def tasks(runs: int, duration: float) -> tuple[list, list]:
    """``runs`` distinct tasks of the paper preset (K_fp from 60 to 140), and 2 warm-up tasks (other K_fp)."""
    from hpf_pin.study.spec import load_study

    gains = [round(60 + 80 * k / max(1, runs - 1), 6) for k in range(runs)]
    study = load_study(PAPER, [f"controller.K_fp={','.join(map(str, gains))}"], duration=duration)
    warm = load_study(PAPER, ["controller.K_fp=55,145"], duration=duration)
    return study.tasks(), warm.tasks()


def measure(workers: int, todo: list, warm: list) -> dict:
    """Runs/s of ``todo`` on a fresh LocalCluster of ``workers`` processes, each warmed by one untimed run."""
    from hpf_pin.engine import Engine
    from hpf_pin.study.worker import run_task

    with Engine(workers=workers) as engine:
        addresses = sorted(engine.client.scheduler_info(n_workers=-1)["workers"])
        t0 = time.perf_counter()
        futures = [engine.client.submit(run_task, warm[i % len(warm)], workers=[a], pure=False)
                   for i, a in enumerate(addresses)]
        cold = [f.result() for f in futures]
        cold_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        rows = [row for _, row in engine.map_unordered(run_task, todo)]
        elapsed = time.perf_counter() - t0
    bad = [r for r in rows + cold if r["status"] != "ok"]
    if bad:
        raise SystemExit(f"bench_sweep: a run did not finish ok: {bad[0]['status']} {bad[0]['error']}")
    run_s = statistics.fmean(r["wall_time_s"] for r in rows)
    overhead = elapsed * workers / len(rows) - run_s
    return {"workers": workers, "runs": len(rows), "elapsed_s": elapsed, "runs_per_s": len(rows) / elapsed,
            "run_s": run_s, "sim_s": statistics.fmean(r["sim_time_s"] for r in rows),
            "overhead_ms": 1e3 * overhead, "overhead_fraction": overhead / run_s, "cold_s": cold_s,
            "cold_run_s": max(r["wall_time_s"] for r in cold)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=16, help="timed runs per worker count (default 16)")
    ap.add_argument("--duration", type=float, default=5.0, help="simulation.duration of each run [s] (default 5)")
    ap.add_argument("--min-speedup", type=float, default=1.6, help="2 workers against 1 to PASS (default 1.6)")
    ap.add_argument("--json", metavar="FILE", help="also write the records as JSON")
    args = ap.parse_args()
    if args.runs < 2 or not args.duration > 0:
        ap.error("--runs must be >= 2 and --duration > 0")
    todo, warm = tasks(args.runs, args.duration)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    print(f"{args.runs} runs of {PAPER.name}, duration {args.duration:g} s, {cores} cores, "
          f"load average {os.getloadavg()[0]:.2f} before")
    records = [measure(w, todo, warm) for w in (1, 2)]
    speedup = records[1]["runs_per_s"] / records[0]["runs_per_s"]
    for r in records:
        r["speedup"] = speedup
    print(f"{'workers':>7} {'runs/s':>8} {'elapsed':>9} {'run':>8} {'sim':>8} {'overhead/run':>13} "
          f"{'of the run':>10} {'cold start':>10}")
    for r in records:
        print(f"{r['workers']:>7} {r['runs_per_s']:>8.3f} {r['elapsed_s']:>8.2f}s {r['run_s']:>7.3f}s "
              f"{r['sim_s']:>7.3f}s {r['overhead_ms']:>11.1f}ms {100 * r['overhead_fraction']:>9.1f}% "
              f"{r['cold_s']:>9.2f}s")
    ok = speedup >= args.min_speedup
    print(f"speed-up 2 workers / 1: {speedup:.2f} (>= {args.min_speedup:g}: {'PASS' if ok else 'FAIL'}); "
          f"load average {os.getloadavg()[0]:.2f} after")
    if args.json:
        Path(args.json).write_text(json.dumps(records, indent=2) + "\n")
    return 0 if ok else 1


if __name__ == "__main__":  # the LocalCluster's workers are spawned: they import this file as __mp_main__
    sys.exit(main())
