"""The MuJoCo plant's rigid surface (docs/plants.md, "The rigid surface"), measured.

MuJoCo's default contact with Coulomb friction lifts a tool that slides on it: pressed down by a constant force
and dragged along the surface by a stiff PD at init's circle speed (25 mm/s), the Panda's tool leaves the
surface part of the time with mu = 1, never with mu = 0. Frictionless, init's Panda and UR5 scenarios stay in
contact and meet 5 % of F_d and 1 mm with the gains docs/plants.md names.
"""

from __future__ import annotations

import numpy as np
import pytest

from hpf_pin.config import parse_config
from hpf_pin.init import scenario_for
from hpf_pin.metrics import compute_metrics

pytest.importorskip("mujoco")

from hpf_pin.scenario import build_scenario  # noqa: E402

# docs/plants.md: gains for init's Panda scenario on the frictionless rigid surface
PANDA_RIGID = {"auto_gains": {"damping_bandwidth": 0.2098, "observer_bandwidth": 0.1123},
               "controller": {"K_fp": 55.63, "K_pp": 3.784, "gamma": 3890.0}, "observer": {"gamma": 995.9}}
# docs/plants.md: gains for init's UR5 scenario on the frictionless rigid surface
UR5_RIGID = {"auto_gains": {"damping_bandwidth": 0.28, "observer_bandwidth": 0.065},
             "controller": {"K_fp": 10.8, "K_pp": 205.0, "gamma": 23000.0}, "observer": {"gamma": 200.0}}


def _init(robot: str, plant: dict, duration: float, gains: dict | None = None):
    data = scenario_for(robot, engine="mujoco").data
    data["plant"].update(plant)
    data["simulation"]["duration"] = duration
    for section, values in (gains or {}).items():
        data[section] = {**data.get(section, {}), **values}
    return build_scenario(parse_config(data, ".", source=f"init {robot} --engine mujoco"))


def _slide(sim, force: float, speed: float) -> float:
    """The share of 1.5 s in which a tool pressed with ``force`` [N] and dragged at ``speed`` [m/s] along the
    surface (after 1 s at rest) has no contact force; gravity compensated with the actual arm, no controller."""
    p, r = sim.plant, sim.plant.robot
    n = sim.env.U_s[:, 0]
    along = np.cross(n, [1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    along /= np.linalg.norm(along)
    p.reset()
    X0, lost = None, 0
    for k in range(2500):
        q, F_e = p.measure()
        X, J = p.measured_kinematics()
        X0 = X.copy() if X0 is None else X0
        t = k * 1e-3
        e = X - X0 - along * speed * max(0.0, t - 1.0)
        V = J @ p.v - (along * speed if t > 1.0 else 0.0)
        f = force * n - 4000.0 * (e - n * (n @ e)) - 400.0 * (V - n * (n @ V))
        p.step(r.rnea(q, np.zeros(r.n), np.zeros(r.n)) + J.T @ f - 2.0 * p.v, 1e-3)
        lost += t > 1.0 and n @ F_e <= 0.0
    return lost / 1500


@pytest.mark.slow
def test_mujocos_default_contact_lifts_a_sliding_tool_unless_frictionless():
    sims = {mu: _init("panda", {"contact": "rigid", "mu": mu, "disturbance": None}, 3.0) for mu in (0.0, 1.0)}
    assert _slide(sims[1.0], 13.0, 0.0) == 0.0  # at rest it holds the push
    assert _slide(sims[1.0], 13.0, 0.025) > 0.05
    assert _slide(sims[0.0], 13.0, 0.025) == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("robot, gains", [("panda", PANDA_RIGID), ("ur5", UR5_RIGID)])
def test_init_scenarios_on_the_frictionless_rigid_surface_with_the_named_gains(robot, gains):
    sim = _init(robot, {"contact": "rigid", "mu": 0.0}, 10.0, gains)
    result = sim.run()
    m = compute_metrics(result)
    F_d = float(np.max(np.abs(result.arrays["F_d"])))
    window = result.arrays["t"] >= m["window_start"]
    assert np.all(result.arrays["F"][window, 0] > 0.5 * F_d)  # in contact over the settled window
    assert m["rms_force_error"] <= 0.05 * F_d and m["rms_position_error"] <= 1e-3
