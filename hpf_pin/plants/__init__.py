"""Plant engines: what integrates the actual arm's dynamics.

``native`` is :class:`hpf_pin.plant.Plant` (Pinocchio's ABA and RK4, written here). ``mujoco``
builds the same actual arm, from the same URDF text, in MuJoCo (:mod:`.mujoco_model`); it needs
the optional ``mujoco`` package (:func:`.engines.require_mujoco`).
"""

from .engines import ENGINES, require_mujoco

__all__ = ["ENGINES", "require_mujoco"]
