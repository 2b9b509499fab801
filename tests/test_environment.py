"""The K, K+, K- decomposition of Eqs. (7) and (30), signs, and unilateral contact."""

from __future__ import annotations

import numpy as np
import pytest

from hpf_pin.environment import ContactEnvironment
from hpf_pin.errors import ConfigError


def _check_identities(env: ContactEnvironment, rank: int):
    m, s = env.m, env.s
    assert s == rank
    assert env.K.shape == (s, m) and np.linalg.matrix_rank(env.K) == s
    assert np.allclose(env.K @ env.K_plus, np.eye(s), atol=1e-10)  # K K+ = I_s
    assert np.allclose(env.K_plus, np.linalg.pinv(env.K), atol=1e-12)  # K+ is the pseudo-inverse
    assert np.allclose((env.K_plus @ env.K).T, env.K_plus @ env.K, atol=1e-12)  # an orthogonal projector
    assert np.allclose(env.K_minus @ env.K_minus.T, env.K_minus, atol=1e-10)  # so is K- (Eq. 30)
    assert np.allclose(env.K_minus @ env.K_minus, env.K_minus, atol=1e-10)  # idempotent
    assert np.allclose(env.K @ env.K_minus, 0, atol=1e-9)  # K K- = 0
    assert np.allclose(env.K_minus @ env.K_plus, 0, atol=1e-10)
    # every force component is a combination of F = K (X - X_e): K_e = U_s K
    assert np.allclose(env.U_s @ env.K, env.K_e, atol=1e-9)


def test_paper_wall_decomposition():
    env = ContactEnvironment(np.diag([2000.0, 0.0]), [1.0, 0.0])
    _check_identities(env, 1)
    assert np.allclose(env.K, [[2000.0, 0.0]])  # ERRATA 8
    assert np.allclose(env.K_plus, [[1 / 2000.0], [0.0]])
    assert np.allclose(env.K_minus, np.diag([0.0, 1.0]))


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("rank", [1, 2])
def test_singular_general_stiffness(seed, rank):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(3, rank))
    K_e = 1e3 * A @ A.T  # symmetric PSD of the given rank
    _check_identities(ContactEnvironment(K_e, np.zeros(3)), rank)


def test_force_sign_follows_pushing_normal():
    n = np.array([0.0, 0.0, -1.0])  # pushing down onto a table
    env = ContactEnvironment.plane([0, 0, 0.1], n, 1e4)
    F_e = env.wrench(np.array([0.0, 0.0, 0.099]))  # 1 mm into the surface
    assert env.force(F_e)[0] == pytest.approx(10.0)
    assert np.allclose(env.U_s[:, 0], n)
    # a general K_e with a user direction gives the same sign, whatever the SVD returns
    env2 = ContactEnvironment(1e4 * np.outer(n, n), [0, 0, 0.1], force_directions=[n])
    assert env2.force(env2.wrench(np.array([0.0, 0.0, 0.099])))[0] == pytest.approx(10.0)


def test_unilateral_never_pulls():
    env = ContactEnvironment.plane([1.0, 0.0], [1.0, 0.0], 2000.0)
    assert np.allclose(env.wrench(np.array([0.99, 0.3])), 0.0)
    assert np.allclose(env.wrench(np.array([1.01, 0.3])), [20.0, 0.0])
    bilateral = ContactEnvironment.plane([1.0, 0.0], [1.0, 0.0], 2000.0, unilateral=False)
    assert np.allclose(bilateral.wrench(np.array([0.99, 0.3])), [-20.0, 0.0])


def test_bad_stiffness_is_rejected():
    with pytest.raises(ConfigError, match="zero"):
        ContactEnvironment(np.zeros((2, 2)), [0, 0])
    with pytest.raises(ConfigError, match="rest_position"):
        ContactEnvironment(np.eye(2), [0, 0, 0])
