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
    loop.settle(0.5)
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
