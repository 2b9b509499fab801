"""Arms out of the box: `hpf-pin init ARM && hpf-pin run ARM.yaml`, measured against the bounds.

For each arm it runs exactly the README's two commands (through ``hpf_pin.cli.main``), in a
scratch folder, plus `hpf-pin inspect --json`, and prints a markdown table of the measured
figures against the bounds: RMS force error <= 5 % of F_d and RMS position error <= 1 mm over
the settled window, max |tau_cmd| / limit <= 0.8 over the whole run from t = 0 (the limit the
run's metrics use: the URDF's, or a physics-based one where the URDF's is a placeholder), a
stable linearised loop (`inspect`), and no joint beyond its URDF position limits. An arm that
`init` refuses (exit 2, with a reason) is a row with that reason, not a failure of the bench.

An arm is ``NAME`` (a bundled robot), ``NAME:EE`` (with ``--ee EE``), or a URDF path
(``PATH.urdf`` or ``PATH.urdf:EE``). The default list: the eight reference arms, finger_edu,
the Allegro hand's finger, baxter's right arm, so100 and the two URDFs of tests/robots/.

    PYTHONPATH=$PWD .venv/bin/python bench/bench_arms.py [--arms ARM ...] [--sensors PROFILE] [--duration S]
        [--out DIR] [--json FILE]

``--sensors PROFILE`` writes each scenario with `hpf-pin init ARM --sensors PROFILE` (the profile's sensors, drives
and control period); the stability column then gives the delay margin too.

Exit 0 when every arm meets the bounds or is refused, at most two are refused and none of the
eight reference arms is; 1 otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import re
import tempfile
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from hpf_pin.cli import main

ROOT = Path(__file__).resolve().parent.parent
ARMS = ["ur3", "ur5", "ur10", "panda", "xarm7", "z1", "kinova", "so101"]  # must never be refused
MORE = ["finger_edu", "allegro_right_hand:link_3.0_tip", "baxter:right_gripper", "so100",
        str(ROOT / "tests" / "robots" / "iiwa_like.urdf"), str(ROOT / "tests" / "robots" / "scara.urdf")]
EXIT_REFUSED = 2  # init: no scenario passes its own checks (one line says why)
MOST_REFUSED = 2
BOUNDS = dict(force_pct=5.0, position_mm=1.0, torque_ratio=0.8)


def parse_spec(spec: str) -> tuple[str, Optional[str], str]:
    """(robot argument of init, --ee or None, label) of ``NAME``, ``NAME:EE``, ``PATH`` or ``PATH:EE``."""
    robot, ee = spec, None
    head, sep, tail = spec.rpartition(":")
    if sep and head and "/" not in tail and not tail.endswith(".urdf"):
        robot, ee = head, tail
    is_path = robot.endswith(".urdf") or "/" in robot
    label = Path(robot).stem if is_path else robot
    return robot, ee, label + (f":{ee}" if ee else "")


def _call(argv: list[str]) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of one hpf-pin command, run in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except Exception as exc:  # main never raises; if it does, the row says so
            code = -1
            print(f"hpf-pin: crash: {type(exc).__name__}: {exc}", file=err)
    return code, out.getvalue(), err.getvalue()


def _said(stderr: str, kind: str = "error") -> str:
    """The last ``hpf-pin: KIND`` line a command printed (else its last line)."""
    lines = [ln for ln in stderr.splitlines() if ln.startswith(f"hpf-pin: {kind}")]
    return lines[-1] if lines else (stderr.strip().splitlines() or [""])[-1]


def _log_figures(cfg: Path, log: dict) -> dict:
    """From the log: steps with some joint beyond its URDF position limits and the worst excursion;
    steps with some |v_j| above its URDF velocity limit, and max |v_j| / limit; where
    |tau_cmd| / URDF effort limit peaks (joint, time) and its value in the first period."""
    from hpf_pin.config import load_config
    from hpf_pin.scenario import build_models

    robot = build_models(load_config(cfg)).actual
    lo, hi = robot.position_limits()
    limited = ~robot.manifold.continuous & np.isfinite(lo) & np.isfinite(hi) & (lo < hi)
    q, t = log["q"], log["t"]
    theta = q if q.shape[1] == robot.n else np.array([robot.chart(row) for row in q])
    over = np.where(limited, np.maximum(theta - hi, lo - theta), -np.inf)  # > 0: beyond a limit [rad or m]
    beyond = np.any(over > 1e-9, axis=1)
    out = {"log_limit_steps": int(np.sum(beyond)), "limit_joint": None}
    if limited.any():  # the closest any joint came to a limit [rad or m] (< 0: beyond it)
        k, j = np.unravel_index(np.argmax(over), over.shape)
        out.update(limit_margin=float(-over[k, j]), limit_margin_joint=robot.joint_names[j])
    if beyond.any():
        k, j = np.unravel_index(np.argmax(over), over.shape)
        out.update(limit_joint=robot.joint_names[j], limit_excess=float(over[k, j]),
                   limit_first_t=float(t[np.flatnonzero(beyond)[0]]), limit_value=float(theta[k, j]),
                   limit_range=[float(lo[j]), float(hi[j])])
    vmax = np.asarray(robot.model.velocityLimit, dtype=float)
    fast = np.abs(log["v"]) > np.where(vmax > 0, vmax, np.inf)
    out["log_velocity_steps"] = int(np.sum(np.any(fast, axis=1)))
    out["velocity_ratio"] = float(np.max(np.abs(log["v"]) / np.where(vmax > 0, vmax, np.inf), initial=0.0))
    ratio = np.abs(log["tau_cmd"]) / robot.effort_limit
    if len(ratio):
        k, j = np.unravel_index(np.argmax(ratio), ratio.shape)
        out.update(urdf_torque_ratio=float(ratio[k, j]), torque_peak_joint=robot.joint_names[j],
                   torque_peak_t=float(t[k]), first_period_ratio=float(ratio[0].max()))
    return out


def _limit_source(m: dict, data: dict) -> str:
    """Where the torque limit of max_torque_ratio comes from: the metrics' word, else the config's."""
    for key in ("effort_limit_source", "limit_source"):
        if m.get(key):
            return str(m[key])
    robot = data.get("robot") or {}
    return "physics-based" if robot.get("effort_limit") is not None else "URDF"


def _final_force(cfg: Path, duration: Optional[float]) -> float:
    """|F_d| at the end of the configured run [N], from the config's force profiles."""
    from hpf_pin.config import load_config
    from hpf_pin.scenario import build_trajectory

    c = load_config(cfg)
    force = build_trajectory(c.task.force, len(c.task.force), "task.force")
    return float(np.linalg.norm(force.value(duration or c.simulation.duration)))


def measure(spec: str, folder: Path, duration: Optional[float], sensors: Optional[str] = None) -> dict:
    """Init (with the sensor profile ``sensors``, if given), run and inspect one arm in ``folder``; the figures of
    its table row."""
    robot, ee, label = parse_spec(spec)
    safe = re.sub(r"[^A-Za-z0-9_.+-]", "_", label)
    cfg, out = folder / f"{safe}.yaml", folder / safe
    row: dict = {"arm": label, "spec": spec, "config": str(cfg)}
    extra = (["--ee", ee] if ee else []) + (["--sensors", sensors] if sensors else [])
    code, said, err = _call(["init", robot, "--out", str(cfg), "--overwrite"] + extra)
    row.update(init_exit=code, init_said=said.strip(), init_warnings=[ln for ln in err.splitlines() if "warning" in ln])
    if code != 0:
        row["note"] = _said(err)
        return row
    return measure_config(cfg, out, duration, row)


def measure_config(cfg: Path, out: Path, duration: Optional[float], row: Optional[dict] = None) -> dict:
    """Run and inspect one written scenario into ``out``; its figures added to ``row``."""
    row = {} if row is None else row
    data = yaml.safe_load(cfg.read_text())
    row["n"] = len(data["robot"]["q0"])
    run = ["run", str(cfg), "--out", str(out), "--no-progress", "--no-figure", "--overwrite"]
    row["run_exit"], _, err = _call(run + (["--duration", str(duration)] if duration else []))
    row["run_warnings"] = [ln for ln in err.splitlines() if "warning" in ln]
    if row["run_exit"] != 0:
        row["note"] = _said(err)
    code, text, err = _call(["inspect", "--json", str(cfg)])
    rep = json.loads(text) if code == 0 else {}
    row.update(stable=rep.get("stable"), spectral_radius=rep.get("spectral_radius"),
               free_space_radius=rep.get("free_space_radius"), delay_margin=rep.get("delay_margin_periods"))
    metrics = out / "metrics.json"
    if not metrics.is_file():
        row.setdefault("note", "no metrics.json")
        return row
    m = json.loads(metrics.read_text())
    log = dict(np.load(out / "log.npz")) if (out / "log.npz").is_file() else None
    F_d = _final_force(cfg, duration)
    rf, rp = m.get("rms_force_error"), m.get("rms_position_error")
    row.update(F_d=F_d, rms_force=rf, force_pct=None if rf is None else 100 * rf / F_d,
               rms_position_mm=None if rp is None else 1e3 * rp, torque_ratio=m.get("max_torque_ratio"),
               torque_limit_steps=m.get("torque_limit_steps"), joint_limit_steps=m.get("joint_limit_steps"),
               velocity_limit_steps=m.get("velocity_limit_steps"), limit_source=_limit_source(m, data),
               diverged=m.get("diverged"), wall_time_s=m.get("wall_time_s"), contact_time=m.get("contact_time"))
    if log is not None:
        row.update(_log_figures(cfg, log))
    return row


def limit_steps(r: dict) -> Optional[int]:
    """Steps at a joint limit: the metric when the run reports it, else counted from the log."""
    v = r.get("joint_limit_steps")
    return r.get("log_limit_steps") if v is None else v


def refused(r: dict) -> bool:
    return r.get("init_exit") == EXIT_REFUSED


def passes(r: dict) -> bool:
    """The bounds: every figure measured, within its bound, stable, no joint limit reached."""
    need = ("force_pct", "rms_position_mm", "torque_ratio")
    if r.get("init_exit") != 0 or r.get("run_exit") != 0 or any(r.get(k) is None for k in need):
        return False
    return bool(r["force_pct"] <= BOUNDS["force_pct"] and r["rms_position_mm"] <= BOUNDS["position_mm"]
                and r["torque_ratio"] <= BOUNDS["torque_ratio"] and r.get("stable") is True
                and limit_steps(r) == 0)


def verdict(rows: list[dict]) -> tuple[bool, str]:
    """(the bench passes, why not)."""
    bad = [r["arm"] for r in rows if not refused(r) and not passes(r)]
    out = [r["arm"] for r in rows if refused(r)]
    core = [a for a in out if a in ARMS]
    why = []
    if bad:
        why.append(f"outside the bounds: {', '.join(bad)}")
    if len(out) > MOST_REFUSED:
        why.append(f"{len(out)} refused (at most {MOST_REFUSED}): {', '.join(out)}")
    if core:
        why.append(f"reference arms refused: {', '.join(core)}")
    return not why, "; ".join(why)


def _f(v, fmt: str, unit: str = "") -> str:
    return "-" if v is None else f"{v:{fmt}}{unit}"


def _limits_cell(r: dict) -> str:
    steps = limit_steps(r)
    if steps is None:
        return "-"
    if not steps:
        return "0"
    src = "" if r.get("joint_limit_steps") is not None else " (log)"
    where = (f": {r['limit_joint']} by {r['limit_excess']:.3g} from {r['limit_first_t']:.3f} s"
             if r.get("limit_joint") else "")
    return f"{steps}{src}{where}"


def _velocity_cell(r: dict) -> str:
    steps = r.get("velocity_limit_steps")
    if steps is None:
        steps = r.get("log_velocity_steps")
        return "-" if steps is None else f"{steps} (log; max {r['velocity_ratio']:.2f})"
    return str(steps)


def table(rows: list[dict]) -> str:
    out = ["| arm | n | F_d | limit | RMS force error | RMS position error | max torque / limit | "
           "joint limit steps | velocity limit steps | stable (radius) | init | ok | note |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        force = "-" if r.get("rms_force") is None else f"{r['rms_force']:.3g} N ({r['force_pct']:.2f} %)"
        margin = "" if r.get("delay_margin") is None else f", delay margin {r['delay_margin']}"
        stable = "-" if r.get("stable") is None else (
            f"{'yes' if r['stable'] else 'NO'} ({_f(r.get('spectral_radius'), '.5f')}{margin})")
        ok = "refused" if refused(r) else ("yes" if passes(r) else "NO")
        note = (r.get("note") or "").replace("|", "/")
        out.append(f"| {r['arm']} | {r.get('n', '-')} | {_f(r.get('F_d'), 'g', ' N')} | {r.get('limit_source', '-')} | "
                   f"{force} | {_f(r.get('rms_position_mm'), '.3f', ' mm')} | {_f(r.get('torque_ratio'), '.2f')} | "
                   f"{_limits_cell(r)} | {_velocity_cell(r)} | {stable} | {r.get('init_exit')} | {ok} | {note} |")
    return "\n".join(out)


def cli(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--arms", nargs="+", default=ARMS + MORE, help="NAME, NAME:EE, PATH.urdf or PATH.urdf:EE")
    p.add_argument("--sensors", metavar="PROFILE", help="write each scenario with init --sensors PROFILE")
    p.add_argument("--duration", type=float, help="override the run length of the written configs [s]")
    p.add_argument("--out", help="keep the configs and runs here (default: a temporary folder)")
    p.add_argument("--json", help="also write every row's figures to this file")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.out or tmp).resolve()
        folder.mkdir(parents=True, exist_ok=True)
        rows = [measure(a, folder, args.duration, args.sensors) for a in args.arms]
    print(table(rows))
    ok, why = verdict(rows)
    print("\nall arms within the bounds or refused" if ok else f"\nFAILED: {why}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1, default=str))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(cli())
