"""The eight example-robot-data arms, out of the box: `hpf-pin init NAME && hpf-pin run NAME.yaml`.

For each arm it runs exactly the README's two commands (through ``hpf_pin.cli.main``), in a
scratch folder, plus `hpf-pin inspect --json`, and prints a markdown table of the measured
figures against the bounds: RMS force error <= 5 % of the final F_d, RMS position error
<= 1 mm, every commanded torque <= 80 % of its URDF limit, and a stable linearised loop.

    .venv/bin/python bench/bench_arms.py [--arms ur3 ur5 ...] [--duration S] [--out DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import tempfile
from pathlib import Path

import yaml

from hpf_pin.cli import main

ARMS = ["ur3", "ur5", "ur10", "panda", "xarm7", "z1", "kinova", "so101"]


def measure(name: str, folder: Path, duration: float | None) -> dict:
    """Init, run and inspect one arm in ``folder``; the figures of its table row."""
    cfg = folder / f"{name}.yaml"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["init", name, "--out", str(cfg), "--overwrite"]) == 0
        run = ["run", str(cfg), "--out", str(folder / name), "--no-progress", "--no-figure"]
        code = main(run + (["--duration", str(duration)] if duration else []))
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        main(["inspect", "--json", str(cfg)])
    rep = json.loads(buf.getvalue())
    m = json.loads((folder / name / "metrics.json").read_text())
    data = yaml.safe_load(cfg.read_text())
    F_d = float(data["task"]["force"][0]["end"])
    return {"arm": name, "n": len(data["robot"]["q0"]), "F_d": F_d, "exit": code,
            "rms_force": m["rms_force_error"], "force_pct": 100 * m["rms_force_error"] / F_d,
            "rms_position_mm": 1e3 * m["rms_position_error"], "torque_ratio": m["max_torque_ratio"],
            "spectral_radius": rep["spectral_radius"], "stable": rep["stable"], "wall_time_s": m["wall_time_s"]}


def passes(r: dict) -> bool:
    return (r["exit"] == 0 and r["force_pct"] <= 5.0 and r["rms_position_mm"] <= 1.0
            and r["torque_ratio"] <= 0.8 and r["stable"])


def table(rows: list[dict]) -> str:
    out = ["| arm | n | F_d | RMS force error | RMS position error | max torque / limit | spectral radius | ok |",
           "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {r['arm']} | {r['n']} | {r['F_d']:g} N | {r['rms_force']:.3g} N ({r['force_pct']:.2f} %) | "
                   f"{r['rms_position_mm']:.3f} mm | {r['torque_ratio']:.2f} | {r['spectral_radius']:.5f} | "
                   f"{'yes' if passes(r) else 'NO'} |")
    return "\n".join(out)


def cli(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--arms", nargs="+", default=ARMS)
    p.add_argument("--duration", type=float, help="override the 10 s of the written configs")
    p.add_argument("--out", help="keep the configs and runs here (default: a temporary folder)")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.out or tmp)
        folder.mkdir(parents=True, exist_ok=True)
        rows = [measure(a, folder, args.duration) for a in args.arms]
    print(table(rows))
    return 0 if all(passes(r) for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(cli())
