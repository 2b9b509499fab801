"""The NN observer converges on a known motion of the actual arm."""

from __future__ import annotations

import numpy as np
import pytest

from hpf_pin.environment import ContactEnvironment
from hpf_pin.methods import NNOConfig, build_observer
from hpf_pin.observers import ObserverContext
from hpf_pin.plant import Plant

DT = 1e-3


def _run_observer(plant_robot, nominal, cfg, T=3.0):
    """Drive the arm along a sine with a PD law on the true state; observe from q only."""
    env = ContactEnvironment.plane([10.0, 0.0], [1.0, 0.0], 1.0)  # never touched
    q0 = np.array([0.5, -1.0])
    plant = Plant(plant_robot, env, q0, np.zeros(2), viscous=[5.0, 3.0], substeps=2)
    obs = build_observer(cfg, ObserverContext(nominal, DT, q0))
    errs, qerrs = [], []
    for k in range(int(T / DT)):
        t = k * DT
        q, F_e = plant.measure()
        q_hat, v_hat = obs.update(q)
        qd = q0 + 0.4 * np.sin(2 * t) * np.array([1.0, -1.0])
        vd = 0.8 * np.cos(2 * t) * np.array([1.0, -1.0])
        tau = plant_robot.gravity(q) + 400 * (qd - q) + 40 * (vd - plant.v)
        errs.append(np.linalg.norm(plant.v - v_hat))
        qerrs.append(np.linalg.norm(q - q_hat))
        obs.predict(q, tau, np.zeros(2), nominal.terms(q, v_hat))
        plant.step(tau, DT)
    return np.array(errs), np.array(qerrs)


def _rms(x):
    return float(np.sqrt(np.mean(x**2)))


def test_converges_with_exact_model(two_link):
    cfg = NNOConfig(v_hat0=[1.0, -1.0], robust={"type": "sat", "phi": 1e-3})
    e, eq = _run_observer(two_link, two_link, cfg)
    assert e[0] == pytest.approx(np.sqrt(2), rel=1e-6)  # the initial error
    assert _rms(e[-1000:]) < 0.02  # [rad/s]
    assert _rms(eq[-1000:]) < 1e-3  # [rad]


def test_converges_with_the_paper_nominal_model(two_link, two_link_nominal):
    cfg = NNOConfig(v_hat0=[1.0, -1.0])  # the paper's gains, sgn robust term
    e, eq = _run_observer(two_link, two_link_nominal, cfg)
    # sgn at 1 kHz chatters: each step moves x^2 by up to rho_o dt = 0.05 rad/s
    assert _rms(e[-1000:]) < 5 * 50.0 * DT
    assert _rms(e[-1000:]) < 0.2 * e[0]  # well below the initial error of sqrt(2) rad/s
    assert _rms(eq[-1000:]) < 1e-3  # [rad]


def test_printed_robust_sign_does_not_converge(two_link, two_link_nominal):
    """ERRATA 1: with Eq. (28)'s printed sign the robust term pushes x^1 away from q.

    The error then rests where K2 x~1 balances rho_o, about rho_o / K2 = 0.125 rad.
    """
    _, good = _run_observer(two_link, two_link_nominal, NNOConfig(v_hat0=[1.0, -1.0]))
    _, bad = _run_observer(two_link, two_link_nominal, NNOConfig(v_hat0=[1.0, -1.0], rho=-50.0))
    assert _rms(bad[-1000:]) > 0.05 > 20 * _rms(good[-1000:])
