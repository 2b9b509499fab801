"""Controllers on the paper's scenario with the oracle observer, and every sign checked.

Short runs (2 s) with true velocities, so that only the controller is tested. Errors
are RMS over t in [1, 2] s. A sign is checked by flipping it (negating the one gain or
term it multiplies) and asserting that the run then diverges or misses the bound that
the correct controller meets.
"""

from __future__ import annotations

import numpy as np
import pytest

import hpf_pin.controllers.hpftc as hpftc_mod
import hpf_pin.controllers.ihpfc as ihpfc_mod
import hpf_pin.controllers.nnbrhfpc as nnbrhfpc_mod
from hpf_pin.controllers.hybrid import HybridController
from hpf_pin.robust import switch

from ._loop import errors, paper_sim

ORACLE = {"type": "oracle"}
T0, DURATION = 1.0, 2.0  # [s]

# Each controller as in the paper's Case 1 / Case 2 configs.
BASE = {
    "hpftc": {"type": "hpftc"},
    "ihpfc": {"type": "ihpfc", "K_f": 1.0, "gamma_delta": 200.0, "delta_max": 50.0},
    "nnbrhfpc": {"type": "nnbrhfpc", "K_f": 1.0},
    "nnahpfc": {"type": "nnahpfc", "F_W": 100.0, "G_V": 100.0, "K_z": 5.0, "kappa": 0.02},
    "raibert_craig": {"type": "raibert_craig"},
}
# Bounds: 5 % of max F_d (24 N) and 5 mm for the sliding-variable controllers; the
# classical Raibert-Craig has no learning, no robust term and no position integral, so
# its nominal-model error stays: 25 % of max F_d and 2 % of the 1.5 m move.
BOUNDS = {"raibert_craig": (6.0, 0.030)}
DEFAULT_BOUND = (1.2, 0.005)  # [N], [m]


def run(controller: dict, mutate=None):
    sim = paper_sim(ORACLE, controller, DURATION)
    if mutate is not None:
        mutate(sim.controller)
    return errors(sim.run(), T0)


def within(err, bound) -> bool:
    return err[0] < bound[0] and err[1] < bound[1]


@pytest.mark.parametrize("name", list(BASE))
def test_stable_on_paper_scenario_with_oracle(name):
    err = run(BASE[name])
    bound = BOUNDS.get(name, DEFAULT_BOUND)
    assert within(err, bound), f"{name}: RMS errors {err[0]:.3g} N, {1e3 * err[1]:.3g} mm; bound {bound}"


def neg(attr):
    def f(ctrl):
        setattr(ctrl, attr, -getattr(ctrl, attr))
    f.__name__ = f"-{attr}"
    return f


def neg_ref(attr):
    """Flip K_pp or K_fp inside the shared reference dq_r, ddq_r, s^."""
    def f(ctrl):
        setattr(ctrl.reference, attr, -getattr(ctrl.reference, attr))
    return f


# (controller config, flip): each flip must make the run diverge or miss the bound.
FLIPS = {
    "hpftc-K_d": ("hpftc", neg("K_d")),
    "ihpfc-K_d": ("ihpfc", neg("K_d")),
    "nnbrhfpc-K_d": ("nnbrhfpc", neg("K_d")),
    # NNAHPFC's robust term K_z (||Z^|| + Z_B) s^ is itself a damping that grows with the
    # weights, and it rescues a flipped K_d; with K_z = 0 the flip must diverge.
    "nnahpfc(K_z=0)-K_d": ({**BASE["nnahpfc"], "K_z": 0.0}, neg("K_d")),
    "nnahpfc-K_z": ("nnahpfc", neg("K_z")),
    "reference-K_pp": ("hpftc", neg_ref("K_pp")),
    "reference-K_fp": ("hpftc", neg_ref("K_fp")),
    "reference-K_fp(ihpfc)": ("ihpfc", neg_ref("K_fp")),
    "raibert_craig-K_p": ("raibert_craig", neg("K_p")),
    "raibert_craig-K_v": ("raibert_craig", neg("K_v")),
    "raibert_craig-K_Fp": ("raibert_craig", neg("K_Fp")),
    "raibert_craig-K_Fv": ("raibert_craig", neg("K_Fv")),
}


@pytest.mark.parametrize("case", list(FLIPS))
def test_flipped_sign_diverges_or_misses_bound(case):
    ctrl, flip = FLIPS[case]
    name = ctrl if isinstance(ctrl, str) else ctrl["type"]
    cfg = BASE[ctrl] if isinstance(ctrl, str) else ctrl
    if not isinstance(ctrl, str):  # the unflipped variant must meet the bound first
        assert within(run(cfg), BOUNDS.get(name, DEFAULT_BOUND))
    err = run(cfg, flip)
    assert not within(err, BOUNDS.get(name, DEFAULT_BOUND)), f"{case}: still {err[0]:.3g} N, {1e3 * err[1]:.3g} mm"


@pytest.mark.parametrize("module", [hpftc_mod, ihpfc_mod, nnbrhfpc_mod], ids=["hpftc", "ihpfc", "nnbrhfpc"])
def test_flipped_robust_term_misses_bound(module, monkeypatch):
    """-rho sgn(s^) (or -delta^ sgn(s^)) opposes s^; +rho sgn(s^) must miss the bound."""
    name = module.__name__.rsplit(".", 1)[1]
    if name == "hpftc":  # its robust term is inside the compiled torque kernel: flip it through rho
        err = run({**BASE[name], "rho": -float(BASE[name].get("rho", 50.0))})
        assert not within(err, DEFAULT_BOUND), f"{name}: still {err[0]:.3g} N, {1e3 * err[1]:.3g} mm"
        return
    monkeypatch.setattr(module, "switch", lambda x, cfg: -switch(x, cfg))
    err = run(BASE[name])
    assert not within(err, DEFAULT_BOUND), f"{name}: still {err[0]:.3g} N, {1e3 * err[1]:.3g} mm"


# The weight laws, with networks that do learn (ERRATA 17: the paper's RBF width 0.5 does
# not activate at the operating point, so its law's sign cannot matter there).
LEARN_RBF = {"rbf": {"layout": "diagonal", "nodes": 20, "range": [-5, 5], "width": 3.0}, "gamma": 500.0}
LEARNING = {
    "ihpfc": {**BASE["ihpfc"], **LEARN_RBF},
    "nnbrhfpc": {**BASE["nnbrhfpc"], **LEARN_RBF},
    "nnahpfc": {**BASE["nnahpfc"], "kappa": 0.0},  # no leakage: only the gradient laws
}
LEARN_BOUND = (0.5, 0.005)  # [N], [m]: about 2 % of max F_d; learning controllers get far below


@pytest.mark.parametrize("name, flip", [
    ("ihpfc", None), ("ihpfc", "gamma"), ("nnbrhfpc", None), ("nnbrhfpc", "gamma"),
    ("nnahpfc", None), ("nnahpfc", "F_W"), ("nnahpfc", "G_V"),
], ids=["ihpfc", "ihpfc-flipped-law", "nnbrhfpc", "nnbrhfpc-flipped-law", "nnahpfc",
        "nnahpfc-flipped-W-law", "nnahpfc-flipped-V-law"])
def test_weight_law_sign(name, flip):
    err = run(LEARNING[name], None if flip is None else neg(flip))
    if flip is None:
        assert within(err, LEARN_BOUND), f"{name}: {err[0]:.3g} N, {1e3 * err[1]:.3g} mm"
    else:
        assert not within(err, LEARN_BOUND), f"{name} with -{flip}: still {err[0]:.3g} N"


# ---------------------------------------------------------------- unit-level signs
def _controller_and_terms(name: str):
    """A controller on the paper's scenario and the model terms at its first period."""
    sim = paper_sim(ORACLE, BASE[name], 0.01)
    q, F_e = sim.plant.measure()
    v = np.array([0.1, -0.2])
    M, C, G = sim.nominal.dynamics(q, v)
    X, J, dJ = sim.kinematics.kinematics(q, v)
    from hpf_pin.robot import ModelTerms

    return sim, ModelTerms(M, C, G, X, J, dJ), q, v


def _push(sim, terms, dtau) -> float:
    """Tip acceleration along the wall's pushing normal caused by dtau [m/s^2]."""
    n = sim.env.U_s[:, 0]
    return float(n @ (terms.J @ np.linalg.solve(terms.M, dtau)))


@pytest.mark.parametrize("name", ["ihpfc", "nnbrhfpc", "nnahpfc"])
@pytest.mark.parametrize("flipped", [False, True], ids=["right", "flipped"])
def test_force_term_pushes_into_wall_when_force_is_low(name, flipped):
    """J^T (lambda_d + K_f lambda~): more F_d pushes harder; more measured F pushes less."""
    sim, terms, _, _ = _controller_and_terms(name)
    c = sim.controller
    K_f = np.full(1, -1.0 if flipped else 1.0)  # the sign convention, whatever the tuned K_f
    F_d, F = np.array([20.0]), np.array([18.0])
    base = HybridController.force_term(c, terms.J, F, F_d, K_f)
    more_F_d = HybridController.force_term(c, terms.J, F, F_d + 1.0, K_f) - base
    more_F = HybridController.force_term(c, terms.J, F + 1.0, F_d, K_f) - base
    ok = _push(sim, terms, more_F_d) > 0 and _push(sim, terms, more_F) < 0
    assert ok != flipped


@pytest.mark.parametrize("flipped", [False, True], ids=["right", "flipped"])
def test_raibert_craig_force_feedforward_pushes_into_wall(flipped):
    """Raising F_d and F together (the same error) adds J^T F_d: a push into the wall."""
    sim, terms, q, v = _controller_and_terms("raibert_craig")
    c = sim.controller
    if flipped:
        c.U_s = -c.U_s
    ref = sim.refs(0.5)
    F = ref.F_d.copy()
    tau0 = c.step(0.5, q, v, F, np.zeros(2), terms, ref)
    c.reset()
    ref2 = ref._replace(F_d=ref.F_d + 1.0)
    tau1 = c.step(0.5, q, v, F + 1.0, np.zeros(2), terms, ref2)
    assert (_push(sim, terms, tau1 - tau0) > 0) != flipped


@pytest.mark.parametrize("name", ["hpftc", "ihpfc", "nnbrhfpc", "nnahpfc"])
def test_sliding_variable_is_velocity_minus_reference(name):
    """s^ = v^ - dq_r equals Eq. (40)'s J+ (K+ E^_F + K- E^_X) + J- e^_x2 (I = J+ J + J-, I = K+ K + K-)."""
    sim, terms, q, v = _controller_and_terms(name)
    c = sim.controller
    ref = sim.refs(0.3)
    F = np.array([21.0])
    sl = c.reference(q, v, F, terms, ref)
    env = sim.env
    E_F = env.K @ terms.J @ v - ref.dF_d + c.K_fp * (F - ref.F_d)  # Eq. (43)
    E_X = terms.J @ v - ref.dX_d + c.K_pp * (terms.X - ref.X_d)
    eq40 = sl.Jp @ (env.K_plus @ E_F + env.K_minus @ E_X) + sl.Jm @ (v - ref.dx_d)
    np.testing.assert_allclose(sl.s_hat, eq40, atol=1e-9)
    np.testing.assert_allclose(sl.s_hat, v - sl.dq_r, atol=1e-9)
    np.testing.assert_allclose(terms.J @ sl.Jm, 0.0, atol=1e-9)  # J J- = 0


OBSERVERS = {
    "nno": None,  # the paper's (the preset's)
    "oracle": ORACLE,
    "hgo": {"type": "hgo", "alpha1": 3.0, "alpha2": 2.0, "eps": 0.002, "model_term": False},
    "hgo-model-ramp": {"type": "hgo", "model_term": True, "anti_peaking": {"type": "ramp"}},
    "hgo-saturation": {"type": "hgo", "anti_peaking": {"type": "saturation", "v_max": 5.0}},
    "fd": {"type": "fd"},
}


@pytest.mark.parametrize("observer", list(OBSERVERS))
@pytest.mark.parametrize("controller", list(BASE))
def test_every_observer_runs_with_every_controller(observer, controller):
    """0.3 s of every pairing runs through, finite and without divergence.

    (The HGO with the model term is a poor choice here, the nominal model being 50 % off:
    with the gain ramp it loses contact for a while. It must still run.)
    """
    sim = paper_sim(OBSERVERS[observer], BASE[controller], 0.3)
    res = sim.run()
    assert res.diverged is None
    assert res.steps == 300
    assert np.all(np.isfinite(res.arrays["tau"])) and np.all(np.isfinite(res.arrays["v_hat"]))
