"""RobotModel against Eq. (61), Properties 1 and 2, finite differences and RNEA."""

from __future__ import annotations

import numpy as np
import pytest

from hpf_pin.errors import FrameNotFound, ModelError
from hpf_pin.robot import RobotModel

from .conftest import PAPER_GRAVITY, TWO_LINK, eq61

RNG = np.random.default_rng(1)
SAMPLES = [(RNG.uniform(-np.pi, np.pi, 2), RNG.uniform(-3, 3, 2)) for _ in range(20)]


@pytest.mark.parametrize("which,params", [("actual", (10, 8, 1.0, 1.0)), ("nominal", (8, 4, 1.1, 0.9))])
def test_eq61_mass_coriolis_gravity(which, params, two_link, two_link_nominal):
    robot = two_link if which == "actual" else two_link_nominal
    for q, v in SAMPLES:
        M, C, G = eq61(q, v, *params)
        assert np.allclose(robot.mass_matrix(q), M, atol=1e-9, rtol=0)
        assert np.allclose(robot.gravity(q), G, atol=1e-9, rtol=0)
        assert np.allclose(robot.coriolis_matrix(q, v), C, atol=1e-9, rtol=0)


def test_terms_agree_with_single_calls(two_link):
    q, v = SAMPLES[0]
    t = two_link.terms(q, v)
    assert np.allclose(t.M, two_link.mass_matrix(q))
    assert np.allclose(t.C, two_link.coriolis_matrix(q, v))
    assert np.allclose(t.G, two_link.gravity(q))
    assert np.allclose(t.X, two_link.ee_position(q))
    assert np.allclose(t.J, two_link.jacobian(q))
    assert np.allclose(t.dJ, two_link.jacobian_dot(q, v))


def test_mass_matrix_symmetric_positive_definite(two_link):
    for q, _ in SAMPLES:
        M = two_link.mass_matrix(q)
        assert np.allclose(M, M.T, atol=1e-12)
        assert np.linalg.eigvalsh(M).min() > 0


def test_mdot_minus_2c_is_skew(two_link):
    eps = 1e-6
    for q, v in SAMPLES:
        dM = (two_link.mass_matrix(two_link.integrate(q, eps * v))
              - two_link.mass_matrix(two_link.integrate(q, -eps * v))) / (2 * eps)
        S = dM - 2 * two_link.coriolis_matrix(q, v)
        assert np.allclose(S, -S.T, atol=1e-6)


def test_jacobian_and_derivative_by_finite_differences(two_link):
    eps = 1e-6
    for q, v in SAMPLES:
        J_fd = np.column_stack([(two_link.ee_position(two_link.integrate(q, eps * e))
                                 - two_link.ee_position(two_link.integrate(q, -eps * e))) / (2 * eps)
                                for e in np.eye(2)])
        assert np.allclose(two_link.jacobian(q), J_fd, atol=1e-7)
        dJ_fd = (two_link.jacobian(two_link.integrate(q, eps * v)) - two_link.jacobian(two_link.integrate(q, -eps * v)))
        dJ_fd = dJ_fd / (2 * eps)
        assert np.allclose(two_link.jacobian_dot(q, v), dJ_fd, atol=1e-6)


def test_paper_start_is_on_the_wall(two_link):
    assert np.allclose(two_link.ee_position(np.array([np.pi / 3, -2 * np.pi / 3])), [1.0, 0.0], atol=1e-12)


def test_inverse_dynamics_matches_rnea(two_link):
    for q, v in SAMPLES[:5]:
        a = RNG.normal(size=2)
        t = two_link.terms(q, v)
        assert np.allclose(t.M @ a + t.C @ v + t.G, two_link.rnea(q, v, a), atol=1e-9)


def test_missing_frame_lists_frames():
    with pytest.raises(FrameNotFound) as info:
        RobotModel.from_urdf(TWO_LINK, "tool0", gravity=PAPER_GRAVITY)
    assert "tool0" in str(info.value) and "ee" in str(info.value) and "link2" in str(info.value)


def test_bad_urdf_is_rejected():
    with pytest.raises(ModelError, match="does not parse"):
        RobotModel.from_urdf_string("<robot name='x'><link", "ee")


def test_floating_base_is_rejected():
    xml = TWO_LINK.read_text().replace('<joint name="joint1" type="revolute">', '<joint name="joint1" type="floating">')
    with pytest.raises(ModelError, match="floating base"):
        RobotModel.from_urdf_string(xml, "ee")


def test_no_actuated_joint_is_rejected():
    xml = """<robot name="r"><link name="a"/><link name="b"/>
      <joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint></robot>"""
    with pytest.raises(ModelError, match="no actuated joint"):
        RobotModel.from_urdf_string(xml, "b")


def test_tree_is_rejected():
    xml = TWO_LINK.read_text().replace("</robot>", """
      <link name="side"><inertial><mass value="1"/>
        <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
      <joint name="side_joint" type="revolute"><parent link="link1"/><child link="side"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>""")
    with pytest.raises(ModelError, match="not a serial chain"):
        RobotModel.from_urdf_string(xml, "ee")


def test_wrong_shape_is_rejected(two_link):
    with pytest.raises(ValueError, match="configuration of 2 coordinates"):
        two_link.mass_matrix(np.zeros(3))
