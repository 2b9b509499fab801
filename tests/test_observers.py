"""Observers on a known motion: convergence, HGO peaking, and sign checks.

The motion q(t) = q0 + a sin(w t) is produced by the torque tau = M0 ddq + C0 dq + G0 of
the nominal model (no contact), so an observer with a model term sees a consistent
model; each observer gets q at 1 kHz and the torque of the period.
"""

from __future__ import annotations

import numpy as np
import pytest

from hpf_pin.config import CONFIG_DIR, parse_config
from hpf_pin.errors import ConfigError
from hpf_pin.methods import build_observer
from hpf_pin.observers import ObserverContext
from hpf_pin.robot import ModelTerms
from hpf_pin.scenario import build_models

from ._loop import _paper

DT = 1e-3  # [s]
A = np.array([0.2, 0.3])  # [rad]
W = 3.0  # [rad/s]
DDQ_MAX = float(np.max(A) * W * W)  # [rad/s^2]


@pytest.fixture(scope="module")
def nominal():
    return build_models(parse_config(_paper(), CONFIG_DIR)).nominal


def _cfg(data: dict):
    return parse_config({**_paper(), "observer": data}, CONFIG_DIR).observer


def drive(observer, nominal, q0, duration=2.0, mutate=None):
    """(t, v, v_hat, q_hat - q) of the observer on the known motion."""
    if mutate is not None:
        mutate(observer)
    observer.reset()
    N = int(round(duration / DT))
    t = np.arange(N) * DT
    out_v, out_vh, out_eq = np.zeros((N, 2)), np.zeros((N, 2)), np.zeros((N, 2))
    zero = np.zeros(2)
    for k in range(N):
        q = q0 + A * np.sin(W * t[k])
        v = A * W * np.cos(W * t[k])
        a = -A * W * W * np.sin(W * t[k])
        q_hat, v_hat = observer.update(q)
        out_v[k], out_vh[k], out_eq[k] = v, v_hat, q_hat - q
        tau = nominal.rnea(q, v, a)
        M, C, G = nominal.dynamics(q, v_hat)
        X, J, dJ = nominal.kinematics(q, v_hat)
        observer.predict(q, tau, zero, ModelTerms(M, C, G, X, J, dJ))
        if not np.all(np.isfinite(v_hat)) or np.max(np.abs(v_hat)) > 1e6:
            return t[: k + 1], out_v[: k + 1], out_vh[: k + 1], out_eq[: k + 1]
    return t, out_v, out_vh, out_eq


def late_rms(t, v, v_hat, duration=2.0):
    """RMS velocity error over the last second; inf if the run stopped early."""
    if t[-1] < duration - 2 * DT:
        return float("inf")
    m = t >= duration - 1.0
    return float(np.sqrt(np.mean(np.sum((v[m] - v_hat[m]) ** 2, axis=1))))


def make(nominal, data, q_hat0=None):
    q0 = np.array([np.pi / 3, -2 * np.pi / 3])
    cfg = _cfg(data)
    if q_hat0 is not None:
        cfg = cfg.model_copy(update={"q_hat0": list(q_hat0)})
    return build_observer(cfg, ObserverContext(nominal, DT, q0, None)), q0


def _neg(attr):
    def f(obs):
        setattr(obs, attr, -getattr(obs, attr))
    return f


# bound: eps alpha1/alpha2 max|ddq| is the HGO's steady error without a model term
# (linear theory, e_v ~ eps (alpha1/alpha2) ddq); x2 margin. With the exact model term
# the error is only the discretisation's, far smaller.
HGO_PLAIN = {"type": "hgo", "alpha1": 9.0, "alpha2": 6.0, "eps": 0.01, "model_term": False}
HGO_MODEL = {**HGO_PLAIN, "model_term": True}
HGO_BOUND = 2.0 * 0.01 * 9.0 / 6.0 * DDQ_MAX
FD = {"type": "fd", "cutoff": 20.0}
# the FD lags by about dt/2 + 1/(2 pi f_c): error <= lag * max|ddq| * sqrt(2 joints), x1.5
FD_BOUND = 1.5 * (DT / 2 + 1 / (2 * np.pi * 20.0)) * DDQ_MAX * np.sqrt(2)


@pytest.mark.parametrize("data, bound, flip", [
    (HGO_PLAIN, HGO_BOUND, None),
    (HGO_PLAIN, HGO_BOUND, "alpha1"),
    (HGO_PLAIN, HGO_BOUND, "alpha2"),
    (HGO_MODEL, 0.05 * HGO_BOUND, None),
    (HGO_MODEL, 0.05 * HGO_BOUND, "alpha2"),
    (FD, FD_BOUND, None),
    (FD, FD_BOUND, "a"),
], ids=["hgo", "hgo-flipped-alpha1", "hgo-flipped-alpha2", "hgo-model", "hgo-model-flipped-alpha2",
        "fd", "fd-flipped-filter"])
def test_observer_converges_on_known_motion(nominal, data, bound, flip):
    obs, q0 = make(nominal, data)
    t, v, vh, _ = drive(obs, nominal, q0, mutate=None if flip is None else _neg(flip))
    err = late_rms(t, v, vh)
    if flip is None:
        assert err < bound, f"RMS velocity error {err:.3g} rad/s over the last second, bound {bound:.3g}"
    else:
        assert not err < bound, f"the flipped {flip} still meets the bound ({err:.3g} < {bound:.3g})"


def test_nno_converges_on_known_motion(nominal):
    """The NNO (paper's gains) stays within 30 % of the velocity amplitude and 2 % of the motion.

    Loose by design: its model term is M0^-1 (tau - tau_e) only, so C0 dq + G0 (tens of
    rad/s^2 here) is left to its network and its sgn term (rho_o = 50 rad/s^2).
    """
    obs, q0 = make(nominal, dict(_paper()["observer"]))
    t, v, vh, eq = drive(obs, nominal, q0)
    assert late_rms(t, v, vh) < 0.3 * float(np.max(A) * W)
    assert float(np.max(np.abs(eq[t >= 1.0]))) < 0.02 * float(np.min(A))  # 2 % of the motion


def test_hgo_model_term_beats_plain_with_exact_model(nominal):
    e = []
    for data in (HGO_PLAIN, HGO_MODEL):
        obs, q0 = make(nominal, data)
        e.append(late_rms(*drive(obs, nominal, q0)[:3]))
    assert e[1] < 0.2 * e[0]


DQ0 = 0.05  # [rad] initial position-estimate error


def _peak(nominal, data):
    obs, q0 = make(nominal, data, q_hat0=np.array([np.pi / 3, -2 * np.pi / 3]) + DQ0)
    t, v, vh, _ = drive(obs, nominal, q0, duration=1.5)
    return float(np.max(np.abs(vh))), late_rms(t, v, vh, duration=1.5)


# Peaking: max|v^| far above the true max|v| = max(A) W = 0.9 rad/s. Without
# anti-peaking it scales as DQ0 / eps (about 4 rad/s here); both cures must keep max|v^|
# within twice the true speed, and the estimate must still converge afterwards.
V_MAX_TRUE = float(np.max(A) * W)  # [rad/s]
PEAK_BOUND = 2.0 * V_MAX_TRUE  # [rad/s]


@pytest.mark.parametrize("anti_peaking", [None, {"type": "ramp", "eps0": 0.2, "t_ramp": 1.0},
                                          {"type": "saturation", "v_max": 1.5}],
                         ids=["none", "ramp", "saturation"])
def test_hgo_peaking_bounded_with_anti_peaking(nominal, anti_peaking):
    peak, late = _peak(nominal, {**HGO_PLAIN, "anti_peaking": anti_peaking})
    if anti_peaking is None:
        assert peak > PEAK_BOUND, f"no peaking without anti-peaking? max|v^| = {peak:.3g} rad/s"
    else:
        assert peak < PEAK_BOUND, f"max|v^| = {peak:.3g} rad/s with {anti_peaking['type']}"
    assert late < HGO_BOUND  # and it still converges


def test_hgo_rejects_unstable_discretisation(nominal):
    with pytest.raises(ConfigError, match="eps"):
        make(nominal, {**HGO_PLAIN, "eps": 0.004})  # dt alpha1 / eps = 2.25 >= 2


def test_hgo_ramp_reaches_final_gain(nominal):
    obs, _ = make(nominal, {**HGO_PLAIN, "anti_peaking": {"type": "ramp", "eps0": 0.2, "t_ramp": 1.0}})
    assert obs.eps(0.0) == pytest.approx(0.2)
    assert obs.eps(0.5) > 0.01 and obs.eps(0.5) < 0.2
    assert obs.eps(1.0) == pytest.approx(0.01)
