"""Analytic derivatives of the desired trajectories against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from hpf_pin.errors import ConfigError
from hpf_pin.trajectories import Constant, ExpRise, PiecewiseLinear, Ramp, Sine, Triangle

CASES = [
    Constant(2.0),
    Ramp(1.0, 3.0, 0.5, 2.5),
    Sine(3.0, 5.0, 0.3, 1.0),
    PiecewiseLinear([0, 1, 3, 4], [0, 2, -1, -1]),
    ExpRise(1.5, 1.0),
    Triangle(20.0, 24.0, 2.0),
]


@pytest.mark.parametrize("traj", CASES, ids=lambda c: type(c).__name__)
def test_derivatives_match_finite_differences(traj):
    h = 1e-6
    for t in np.linspace(0.05, 4.95, 37):
        if any(abs(t - k) < 1e-3 for k in (0.5, 1.0, 2.0, 2.5, 3.0, 4.0)):
            continue  # kinks
        p, dp, ddp = traj(t)
        pm, dpm, _ = traj(t - h)
        pp, dpp, _ = traj(t + h)
        assert dp == pytest.approx((pp - pm) / (2 * h), abs=1e-5)
        assert ddp == pytest.approx((dpp - dpm) / (2 * h), abs=1e-4)


def test_eq62_desired_force():
    F = Triangle(20.0, 24.0, 2.0)
    for t, expected, rate in [(0.0, 20.0, 4.0), (0.5, 22.0, 4.0), (1.0, 24.0, -4.0), (1.5, 22.0, -4.0),
                              (2.25, 21.0, 4.0), (7.5, 22.0, -4.0)]:
        p, dp, ddp = F(t)
        mu = int(t // 2)
        printed = 4 * t + 20 - 8 * mu if t < 2 * mu + 1 else -4 * t + 28 + 8 * mu  # Eq. (62)
        assert p == pytest.approx(expected) and p == pytest.approx(printed)
        assert dp == pytest.approx(rate) and ddp == 0.0


def test_exp_rise_is_the_paper_position():
    X = ExpRise(1.5, 1.0)
    for t in (0.0, 1.0, 3.0):
        assert X(t)[0] == pytest.approx(1.5 * (1 - np.exp(-t)))


def test_bad_trajectories_are_rejected():
    with pytest.raises(ConfigError, match="increase"):
        PiecewiseLinear([0, 2, 1], [0, 1, 2])
    with pytest.raises(ConfigError, match="t1"):
        Ramp(0, 1, 2.0, 1.0)


def test_vector_value_matches_its_components():
    from hpf_pin.trajectories import VectorTrajectory

    sines = VectorTrajectory([Sine(-3.0, 5.0, 1.5707963), Sine(3.0, 5.0), Sine(0.6, 2.0, 0.1, 1.0)])
    mixed = VectorTrajectory([Sine(1.0, 2.0), Triangle(20.0, 24.0, 2.0)])
    for traj in (sines, mixed):
        for t in (0.0, 0.37, 2.9):
            assert np.allclose(traj.value(t), traj(t)[0])
