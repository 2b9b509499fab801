"""Benchmark: a 10 s paper run, per-step cost split into plant, model, observer, controller.

Beside it, a bare loop of the same Pinocchio calls (the plant's RK4 evaluations and the
nominal/kinematic model terms of one period), timed in the same process, gives the
overhead ratio. Prints a table; also the accuracy of each two-link preset.

    .venv/bin/python bench/bench_paper.py [--config CONFIG ...] [--repeat N] [--json FILE] [--sensors FILE]
                                          [--duration S] [--engines ENGINE ...]

``--sensors FILE`` (YAML: a ``sensors`` section, e.g. ``{profile: franka}``, or a mapping ``sensors: {...}`` as
bench/sensors_franka.yaml) puts the sensor layer into every config; its cost per period is the 'sensors' column
(0 without a sensors section: the layer is not called).
``--duration S`` [s] shortens every run (e.g. to time a sensed run before it diverges); default: the config's.
``--engines native mujoco`` runs every config on each plant engine (``plant.engine``), one row each; default: the
config's own. The bare loop is the native plant's Pinocchio calls in either case.

``--json FILE`` also writes one record per config: config, step_us, bare_us, ratio, the
split (plant_us, model_us, observer_us, controller_us, sensors_us), steps, wall_s and the accuracy.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import yaml

from hpf_pin.config import load_config, parse_config, read_config_data
from hpf_pin.metrics import compute_metrics
from hpf_pin.scenario import build_scenario

ROOT = Path(__file__).resolve().parent.parent
PRESETS = ["paper_two_link.yaml", "paper_two_link_smooth.yaml", "two_link_tuned.yaml"]


def bare_loop(sim, steps: int) -> float:
    """Seconds per period for the Pinocchio calls alone: 4 x substeps plant evaluations
    (joint Jacobians, frame placement, frame Jacobian, ABA) plus one period of model terms
    (CRBA, Coriolis matrix, gravity, Jacobian time variation, frame Jacobians)."""
    plant = sim.plant
    pm, pd, fid = plant.robot.model, plant.robot.model.createData(), plant.robot.ee_frame_id
    nom = sim.nominal
    nm, nd = nom.model, nom.model.createData()
    km, kd, kfid = sim.kinematics.model, sim.kinematics.model.createData(), sim.kinematics.ee_frame_id
    LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    q, v, u = plant.q0.copy(), np.zeros(plant.robot.n), np.zeros(plant.robot.n)
    evals = 4 * plant.substeps if plant.integrator == "rk4" else plant.substeps
    t0 = time.perf_counter()
    for _ in range(steps):
        for _ in range(evals):
            pin.computeJointJacobians(pm, pd, q)
            pin.updateFramePlacement(pm, pd, fid)
            pin.getFrameJacobian(pm, pd, fid, LWA)
            pin.aba(pm, pd, q, v, u)
        pin.crba(nm, nd, q)
        pin.computeCoriolisMatrix(nm, nd, q, v)
        pin.computeGeneralizedGravity(nm, nd, q)
        pin.computeJointJacobiansTimeVariation(km, kd, q, v)
        pin.updateFramePlacement(km, kd, kfid)
        pin.getFrameJacobian(km, kd, kfid, LWA)
        pin.getFrameJacobianTimeVariation(km, kd, kfid, LWA)
    return (time.perf_counter() - t0) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", nargs="*", default=PRESETS, help="configs under configs/ or paths")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--json", metavar="FILE", help="also write the table as a JSON list of records")
    ap.add_argument("--sensors", metavar="FILE", help="YAML of a sensors section put into every config")
    ap.add_argument("--duration", type=float, metavar="S", help="run length [s] (default: each config's)")
    ap.add_argument("--engines", nargs="*", choices=["native", "mujoco"], help="plant.engine of each row")
    args = ap.parse_args()
    sensors = yaml.safe_load(Path(args.sensors).read_text()) if args.sensors else None
    if isinstance(sensors, dict) and list(sensors) == ["sensors"]:  # a config's fragment: its section
        sensors = sensors["sensors"]
    rows = []
    for name, engine in [(c, e) for c in args.config for e in (args.engines or [None])]:
        path = Path(name) if Path(name).is_file() else ROOT / "configs" / name
        cfg = load_config(path) if sensors is None else with_sensors(path, sensors)
        if args.duration is not None:
            cfg = cfg.model_copy(update={"simulation": cfg.simulation.model_copy(update={"duration": args.duration})})
        if engine is not None:
            cfg = cfg.model_copy(update={"name": f"{cfg.name} ({engine})",
                                         "plant": cfg.plant.model_copy(update={"engine": engine})})
        sim = build_scenario(cfg)
        best = None
        for _ in range(args.repeat):  # the step time: untimed runs (the timing hooks cost a little)
            r = sim.run()
            if best is None or r.wall_time_s < best.wall_time_s:
                best = r
        splits = [sim.run(timing=True).timing for _ in range(args.repeat)]  # the split, from timed runs
        split = {k: float(np.median([sp[k] for sp in splits])) for k in splits[0]}  # median per component
        best.timing = {**split, "step_us": 1e6 * best.wall_time_s / best.steps}
        bare = bare_loop(sim, min(best.steps, 3000))
        m = compute_metrics(best)
        rows.append((cfg.name, best, bare, m))
    print(f"{'config':<22} {'steps':>6} {'wall s':>7} {'step us':>8} {'plant':>7} {'model':>7} "
          f"{'observer':>8} {'control':>8} {'sensors':>8} {'bare us':>8} {'ratio':>6} {'F rms N':>8} {'X rms mm':>9}")
    for name, r, bare, m in rows:
        tm = r.timing
        print(f"{name:<22} {r.steps:>6} {r.wall_time_s:>7.2f} {tm['step_us']:>8.1f} {tm['plant_us']:>7.1f} "
              f"{tm['model_us']:>7.1f} {tm['observer_us']:>8.1f} {tm['controller_us']:>8.1f} {tm['sensors_us']:>8.1f} "
              f"{1e6 * bare:>8.1f} "
              f"{tm['step_us'] / (1e6 * bare):>6.2f} {accuracy(m['rms_force_error'], 1.0, 8)} "
              f"{accuracy(m['rms_position_error'], 1e3, 9)}")
    print("per-step times in microseconds: 'step' from untimed runs, the split the median of timed runs; 'model' is "
          "the nominal/kinematic terms of one period; 'ratio' = step / bare loop of the same Pinocchio calls.")
    if args.json:
        Path(args.json).write_text(json.dumps([record(name, r, bare, m) for name, r, bare, m in rows], indent=2) + "\n")
        print(f"wrote {args.json}")


def with_sensors(path: Path, sensors: dict):
    """The config at ``path`` with its ``sensors`` section replaced by ``sensors``."""
    path, data = read_config_data(path)  # its extends: bases merged in
    data["sensors"] = sensors
    return parse_config(data, path.resolve().parent, str(path))


def record(name: str, r, bare: float, m: dict) -> dict:
    """One config's row of the table, times in [us]."""
    tm = r.timing
    out = {"config": name, "step_us": tm["step_us"], "bare_us": 1e6 * bare, "ratio": tm["step_us"] / (1e6 * bare)}
    out.update({k: tm[k] for k in ("plant_us", "model_us", "observer_us", "controller_us", "sensors_us")})
    out.update({"steps": r.steps, "wall_s": r.wall_time_s, "rms_force_error": m["rms_force_error"],
                "rms_position_error": m["rms_position_error"]})
    return {k: float(v) if isinstance(v, (int, float, np.floating)) and k != "steps" else v for k, v in out.items()}


def accuracy(value, scale: float, width: int) -> str:
    """``value * scale`` in a column of ``width``, or '-' when the metric is None (a run shorter than its window)."""
    return f"{'-':>{width}}" if value is None else f"{scale * value:>{width}.4f}"


if __name__ == "__main__":
    main()
