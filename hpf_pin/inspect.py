"""What ``hpf-pin inspect`` reports: the model at q0, the resolved gains and the stability check."""

from __future__ import annotations

from typing import Optional, TextIO

import numpy as np

from .stability import check_stability, margin_text
from .text import plural

__all__ = ["inspect_scenario"]


def _joint_rows(robot, nominal) -> list[dict]:
    model = robot.model
    lo, hi = robot.position_limits()  # per DOF, in the chart
    rows = []
    for k, i in enumerate(range(1, model.njoints)):
        j = model.joints[i]
        rows.append({"name": model.names[i], "type": j.shortname(), "lower": float(lo[k]), "upper": float(hi[k]),
                     "effort": float(model.effortLimit[j.idx_v]), "velocity": float(model.velocityLimit[j.idx_v]),
                     "mass": float(model.inertias[i].mass), "nominal_mass": float(nominal.model.inertias[i].mass)})
    return rows


def _gains(cfg) -> dict:
    out = {}
    for section in ("observer", "controller"):
        d = getattr(cfg, section).model_dump(mode="json")
        out[section] = {k: v for k, v in d.items() if k not in ("rbf",)}
    return out


def inspect_scenario(sim, urdf: str = "", stream: Optional[TextIO] = None, stability: bool = True) -> dict:
    """Print (to ``stream``, if given) and return the report of a built Simulation."""
    robot, nominal, cfg = sim.plant.robot, sim.nominal, sim.config
    q0 = sim.plant.q0
    X, J, _ = sim.kinematics.kinematics(q0, np.zeros(robot.n))
    T = robot.ee_placement(q0)
    M0 = nominal.mass_matrix(q0)
    rep = {"robot": robot.name, "urdf": urdf, "n": robot.n, "m": robot.m, "task": robot.task,
           "task_axes": list(robot.task_axes), "ee_frame": robot.ee_frame, "joints": _joint_rows(robot, nominal),
           "tool_position": T.translation.tolist(), "X0": X.tolist(), "manipulability": robot.manipulability(J),
           "dt": sim.dt, "M0_eigenvalues": np.linalg.eigvalsh(M0).tolist(), "gains": _gains(cfg),
           "frames": robot.frame_names()}
    if stability:
        rep.update(check_stability(sim).as_dict())
    if stream is not None:
        _print(rep, sim, stream)
    return rep


def _print(rep: dict, sim, stream: TextIO) -> None:
    P = lambda *a: print(*a, file=stream)  # noqa: E731
    P(f"robot {rep['robot']}: {rep['urdf']}")
    P(f"  n = {plural(rep['n'], 'joint')}, task {rep['task']} {rep['task_axes']} (m = {rep['m']}), "
      f"tool frame {rep['ee_frame']!r}")
    P(f"  {'joint':<24} {'type':<24} {'lower':>8} {'upper':>8} {'effort':>8} {'mass':>8} {'nominal':>8}")
    for j in rep["joints"]:
        P(f"  {j['name']:<24} {j['type']:<24} {j['lower']:>8.3f} {j['upper']:>8.3f} {j['effort']:>8.1f} "
          f"{j['mass']:>8.3f} {j['nominal_mass']:>8.3f}")
    P(f"  total mass {sum(j['mass'] for j in rep['joints']):.3f} kg "
      f"(nominal {sum(j['nominal_mass'] for j in rep['joints']):.3f} kg)")
    P(f"  frames: {', '.join(rep['frames'])}")
    P(f"  tool at q0: position {np.round(rep['tool_position'], 4).tolist()} m")
    P(f"  task X(q0) = {np.round(rep['X0'], 4).tolist()}, manipulability {rep['manipulability']:.3g}")
    lam = rep["M0_eigenvalues"]
    P(f"  nominal M0(q0) eigenvalues {lam[0]:.3g} .. {lam[-1]:.3g} kg m^2, dt = {rep['dt']:g} s")
    if sim.auto_gains is not None:
        P("  auto gains (from the nominal model at q0, dt, k and the URDF limits):")
        for key, why in sim.auto_gains.why.items():
            P(f"    {key:<6} {why}")
    for section in ("observer", "controller"):
        g = rep["gains"][section]
        P(f"  {section}: " + ", ".join(f"{k} = {_short(v)}" for k, v in g.items()))
    if "spectral_radius" in rep:
        P(f"  stability (linearised one-period map, robust terms and learning off): "
          f"spectral radius {rep['spectral_radius']:.6f} in contact "
          f"(F = {np.round(rep['contact_force'] or [], 3).tolist()} N), {rep['free_space_radius']:.6f} in free space"
          + (f" besides {len(rep['neutral_modes'])} neutral mode(s)" if rep["neutral_modes"] else ""))
        verdict = "stable" if rep["stable"] else "UNSTABLE"
        dom = ", ".join(rep["dominant_joints"])
        P(f"  verdict: {verdict}" + (f"; dominant mode on {dom}" if dom else "") +
          (f" ({rep['note']})" if rep["note"] else ""))
        if rep.get("delay_margin_periods") is not None:
            P(f"  delay margin: {margin_text(rep['delay_margin_periods'])}")


def _short(v) -> str:
    a = np.asarray(v, dtype=object)
    if a.dtype == object and isinstance(v, (list, tuple)):
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            return str(v)
        if a.ndim == 2:
            return f"matrix {a.shape[0]}x{a.shape[1]} (diag {np.round(np.diag(a), 4).tolist()})"
        return str(np.round(a, 4).tolist())
    return str(v)
