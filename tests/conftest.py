"""Shared fixtures: the paper's two-link arm (actual and nominal) and the preset paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hpf_pin.config import load_config
from hpf_pin.perturbation import perturb_urdf
from hpf_pin.robot import RobotModel

ROOT = Path(__file__).resolve().parent.parent
TWO_LINK = ROOT / "robots" / "two_link.urdf"
CONFIGS = ROOT / "configs"
PAPER_GRAVITY = (0.0, -9.8, 0.0)


def eq61(q, v, m1, m2, l1, l2, g=9.8):
    """Independent closed-form M, C, G of the paper's Eq. (61) (C per ERRATA 5); tests only."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[(m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2, m2 * l2**2 + m2 * l1 * l2 * c2],
                  [m2 * l2**2 + m2 * l1 * l2 * c2, m2 * l2**2]])
    h = m2 * l1 * l2 * s2
    C = np.array([[-h * v[1], -h * (v[0] + v[1])], [h * v[0], 0.0]])
    G = np.array([(m1 + m2) * l1 * g * np.cos(q[0]) + m2 * l2 * g * np.cos(q[0] + q[1]),
                  m2 * l2 * g * np.cos(q[0] + q[1])])
    return M, C, G


@pytest.fixture(scope="session")
def paper_cfg():
    return load_config(CONFIGS / "paper_two_link.yaml")


@pytest.fixture(scope="session")
def two_link():
    return RobotModel.from_urdf(TWO_LINK, "ee", gravity=PAPER_GRAVITY, task_axes=["x", "y"])


@pytest.fixture(scope="session")
def two_link_nominal(paper_cfg):
    xml = perturb_urdf(TWO_LINK.read_text(), paper_cfg.nominal)
    return RobotModel.from_urdf_string(xml, "ee", gravity=PAPER_GRAVITY, task_axes=["x", "y"])
