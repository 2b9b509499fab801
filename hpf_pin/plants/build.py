"""The plant a config asks for: ``plant.engine`` (native | mujoco) and the MuJoCo plant's own fields.

:func:`engine_plant` takes the native plant the scenario built (the actual arm, its q0, v0, friction,
disturbance, substeps, integrator and joint limits) and returns it, or the MuJoCo plant of the same arm
and terms, built from the same URDF text. The MuJoCo fields default to ``CONTACT``, ``TOOL_RADIUS``, a
plate of :func:`~.mujoco_contact.auto_plate_mass` and, on a rigid surface, friction ``MU``.
"""

from __future__ import annotations

from ..errors import ConfigError
from .engines import require_mujoco

__all__ = ["TOOL_RADIUS", "CONTACT", "MU", "engine_plant"]

TOOL_RADIUS = 0.005  # [m] the tool sphere's radius
CONTACT = "compliant"  # the MuJoCo plant's surface
MU = 1.0  # [-] a rigid surface's friction coefficient (MuJoCo's default)


def engine_plant(cfg, native):
    """The plant of ``cfg.plant.engine``: ``native`` itself, or the MuJoCo plant of its arm and terms."""
    pc = cfg.plant
    if pc.engine == "native":
        return native
    require_mujoco()
    if cfg.environment.type != "plane":
        raise ConfigError(f"environment.type: {cfg.environment.type}: plant.engine: mujoco needs a surface to "
                          "touch (environment.type: plane); a stiffness matrix has no geometry")
    from ..scenario import _read_urdf
    from .mujoco_plant import build_mujoco_plant

    path = cfg.urdf_path()
    field = "robot.name" if cfg.robot.name is not None else "robot.urdf"
    return build_mujoco_plant(
        _read_urdf(path), native.robot, native.env, native.q0, native.v0, dict(cfg.robot.locked),
        source=f"{field}: {path.name}", contact=pc.contact or CONTACT,
        tool_radius=TOOL_RADIUS if pc.tool_radius is None else float(pc.tool_radius),
        plate_mass=None if pc.plate_mass is None else float(pc.plate_mass), mu=MU if pc.mu is None else float(pc.mu),
        dt=float(cfg.simulation.dt),
        substeps=pc.substeps, joint_limits=pc.joint_limits, viscous=native.viscous.copy(),
        coulomb=native.coulomb.copy(), disturbance=native.disturbance, integrator=pc.integrator)
