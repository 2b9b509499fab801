"""Gaussian RBF features, Eq. (9) with the squared norm, and the centre layouts."""

from __future__ import annotations

import numpy as np
import pytest

from hpf_pin.errors import ConfigError
from hpf_pin.methods import RBFConfig
from hpf_pin.rbf import RBFNetwork, build_rbf


def test_features_are_the_squared_norm_gaussian():
    rng = np.random.default_rng(0)
    C = rng.normal(size=(7, 4))
    net = RBFNetwork(C, 0.8)
    x = rng.normal(size=4)
    expected = np.exp(-np.sum((x - C) ** 2, axis=1) / 0.8**2)
    assert np.allclose(net.features(x), expected, rtol=1e-12)
    assert net.features(C[3])[3] == pytest.approx(1.0)


def test_paper_layout_is_diagonal_and_nearly_silent_at_the_operating_point():
    net = RBFNetwork.diagonal(4, 20, -5, 5, 0.5)
    assert net.centres.shape == (20, 4)
    assert np.allclose(net.centres, np.linspace(-5, 5, 20)[:, None])
    # ERRATA 17: at q ~ (1.1, -1.8), v ~ 0 every activation is below 1e-6
    assert net.features(np.array([1.1, -1.8, 0.0, 0.0])).max() < 1e-6


def test_ranges_layout_normalises_each_input():
    cfg = RBFConfig(layout="ranges", nodes=5, width=0.5, q_ranges=[[-3, 3], [0, 1]], v_range=[-2, 2])
    net = build_rbf(cfg, np.array([-1, -1.0]), np.array([1, 1.0]), "rbf")
    # the upper corner of the box maps to the last centre (1, 1, 1, 1)
    assert net.features(np.array([3.0, 1.0, 2.0, 2.0]))[-1] == pytest.approx(1.0)
    assert net.features(np.array([0.0, 0.5, 0.0, 0.0]))[2] == pytest.approx(1.0)


def test_limits_layout_uses_joint_limits_and_rejects_unbounded():
    cfg = RBFConfig(layout="random", nodes=30, width=0.7)
    net = build_rbf(cfg, np.array([-2.0, -1.0]), np.array([2.0, 1.0]), "rbf")
    assert net.N == 30 and np.all(np.abs(net.centres) <= 1)
    with pytest.raises(ConfigError, match="unbounded"):
        build_rbf(cfg, np.array([-np.inf, -1.0]), np.array([np.inf, 1.0]), "observer.rbf")


def test_bad_width_is_rejected():
    with pytest.raises(ConfigError, match="width"):
        RBFNetwork(np.zeros((2, 2)), 0.0)
