"""The closed-loop stability check: the linearised one-period map, against simulation."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import yaml

from hpf_pin.cli import main
from hpf_pin.config import CONFIG_DIR, parse_config
from hpf_pin.scenario import build_scenario
from hpf_pin.stability import _Loop, check_stability, linearise


def _preset(name: str, duration: float = 1.0) -> dict:
    d = yaml.safe_load((CONFIG_DIR / name).read_text())
    d["simulation"]["duration"] = duration
    return d


def _sim(data: dict, base=CONFIG_DIR):
    return build_scenario(parse_config(copy.deepcopy(data), base))


def _robust_off(data: dict) -> dict:
    """The loop the check linearises: no robust terms, no learning, no disturbance."""
    d = copy.deepcopy(data)
    for sec in ("observer", "controller"):
        for key in ("rho", "gamma", "psi_M"):
            if key in d[sec]:
                d[sec][key] = 0.0
    d["plant"].pop("disturbance", None)
    return d


def test_linearisation_predicts_one_period():
    """A small deviation from the equilibrium maps through one period as the Jacobian says."""
    sim = _sim(_preset("ur5_table.yaml"))
    loop = _Loop(sim, contact=True)
    loop.settle(1.0)
    loop.freeze()
    assert loop.equilibrium()
    A = linearise(loop)
    z0 = loop.get()
    dz = np.random.default_rng(0).normal(size=A.shape[0]) * 1e-6
    base = loop.step_map(z0)
    moved = loop.step_map(loop.plus(z0, dz))
    assert np.allclose(loop.minus(moved, base), A @ dz, atol=1e-10, rtol=1e-4)


def test_free_space_has_one_neutral_mode_per_force_direction():
    rep = check_stability(_sim(_preset("ur5_table.yaml")))
    assert len(rep.neutral) == 1 and abs(rep.neutral[0] - 1.0) < 2e-3
    assert rep.free_space_radius < 1.0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ur5_table.yaml", "panda_wall.yaml"])
def test_arm_presets_are_stable_and_settle(name):
    data = _preset(name, 3.0)
    rep = check_stability(_sim(data))
    assert rep.stable and rep.spectral_radius < 1.0 and rep.settled
    res = _sim(_robust_off(data)).run()  # the loop the check linearised, held references aside
    assert res.diverged is None
    F = res["F"][:, 0]
    tail = res["t"] > 2.5
    assert np.ptp(F[tail]) < 0.05 * np.max(np.abs(res["F_d"][:, 0]))  # settled, no oscillation


@pytest.mark.slow
def test_paper_gains_need_their_robust_terms():
    """ERRATA 19: the printed two-link loop is linearly unstable; without sgn it bounces."""
    data = _preset("paper_two_link.yaml", 6.0)
    rep = check_stability(_sim(data))
    assert not rep.stable and 1.0 < rep.spectral_radius < 1.01
    late = slice(3000, None)  # t >= 3 s
    res = _sim(_robust_off(data)).run()
    e_F = res["F"][late, 0] - res["F_d"][late, 0]
    assert res["F"][late, 0].min() == 0.0 and np.sqrt(np.mean(e_F**2)) > 5.0  # loses the wall
    ok = _sim(data).run()  # with the robust terms: in contact, within a few N
    assert ok.diverged is None and np.sqrt(np.mean((ok["F"][late, 0] - ok["F_d"][late, 0]) ** 2)) < 3.0


def test_too_fast_observer_is_unstable_and_diverges():
    data = _preset("ur5_table.yaml")
    data["observer"]["K1"], data["observer"]["K2"] = 2000.0, 1.0e6  # K_d is the preset's
    rep = check_stability(_sim(data))
    assert not rep.stable and rep.spectral_radius > 1.5
    assert _sim(data).run().diverged is not None


def test_inspect_json_has_the_verdict(capsys):
    assert main(["inspect", "--json", str(CONFIG_DIR / "panda_wall.yaml")]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["stable"] is True and isinstance(rep["spectral_radius"], float)
    assert rep["spectral_radius"] < 1.0


def test_inspect_table_prints_the_verdict(capsys):
    assert main(["inspect", str(CONFIG_DIR / "ur5_table.yaml")]) == 0
    out = capsys.readouterr().out
    for word in ("shoulder_pan_joint", "wrist_3_joint", "tool0", "tool at q0", "spectral radius", "verdict: stable"):
        assert word in out


def _xarm7_colinear(tmp_path):
    """The issue's case: all 7 joints at q0 = [0, 0, 0, 1.5, 0, 1.2, 0] (joints 1 and 3 colinear),
    nominal masses x1.2, K_d = 0.12 M0_ii / dt per joint: fine joint by joint, unstable coupled."""
    from hpf_pin.init import scenario_for
    from hpf_pin.scenario import build_models

    d = copy.deepcopy(scenario_for("xarm7").data)
    d["robot"].pop("joints", None)
    d["robot"].pop("locked", None)
    q0 = [0.0, 0.0, 0.0, 1.5, 0.0, 1.2, 0.0]
    d["robot"]["q0"], d["robot"]["v0"] = q0, [0.0] * 7
    d["nominal"] = {"all_links": {"mass_scale": 1.2}}
    d["plant"].pop("disturbance")
    models = build_models(parse_config(copy.deepcopy(d), tmp_path))
    X = models.actual.ee_position(np.array(q0))
    n_ = np.asarray(d["environment"]["normal"], dtype=float)
    d["environment"]["point"] = (X + 0.005 * n_).tolist()
    d["task"]["position"] = [{"type": "constant", "value": float(x)} for x in X + 0.005 * n_]
    M0 = models.nominal.mass_matrix(np.array(q0))
    d["plant"]["viscous"] = np.minimum(1.0, 20.0 * np.diag(models.actual.mass_matrix(np.array(q0)))).tolist()
    d["controller"]["K_d"] = (0.12 * np.diag(M0) / d["simulation"]["dt"]).tolist()
    d["controller"]["K_np"] = 5.0
    assert np.max(0.12 * np.ones(7)) < 0.5  # what the old per-joint K_d dt / M0_ii check called "ok"
    return d


def test_xarm7_colinear_joints_are_unstable_and_diverge(tmp_path, capsys):
    d = _xarm7_colinear(tmp_path)
    path = tmp_path / "xarm7_bad.yaml"
    path.write_text(yaml.safe_dump(d))
    assert main(["inspect", "--json", str(path)]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["stable"] is False and rep["spectral_radius"] > 2.0
    assert {"joint1", "joint3"} <= set(rep["dominant_joints"])
    d["simulation"]["duration"] = 0.5
    assert _sim(d, tmp_path).run().diverged is not None
    d["controller"]["K_d"] = "auto"  # K_d = w_d M0(q0) places every coupled mode
    assert check_stability(_sim(d, tmp_path)).stable
