"""The arm as the viewer draws it: its Pinocchio model and visual geometry from a URDF.

Without visual geometry (or with meshes that cannot be found) the arm is a skeleton:
spheres at the joints and cylinders between them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pinocchio as pin

from ..errors import ViewerError
from ..robot import frame_id
from .shapes import rotation_from_z

__all__ = ["RobotGeometry", "package_dirs", "skeleton_geometry", "load_robot_geometry", "reach"]

_GREY = (0.6, 0.6, 0.65, 1.0)
_ORANGE = (0.95, 0.5, 0.1, 1.0)
_BLUE = (0.2, 0.35, 0.85, 1.0)


def package_dirs(urdf_path: str | Path) -> list[str]:
    """Folders where ``package://`` mesh URIs of a URDF may resolve: the URDF's
    ancestors, and example-robot-data's folders when it is installed."""
    from ..descriptions import package_dirs_for

    dirs = [str(p) for p in Path(urdf_path).resolve().parents]
    return dirs + [d for d in package_dirs_for(urdf_path) if d not in dirs]


@dataclass
class RobotGeometry:
    """The viewer's Pinocchio model of the arm and its visual geometry."""

    model: pin.Model
    visual_model: pin.GeometryModel
    ee_frame_id: int
    skeleton: bool  # True when the shapes are spheres and cylinders made up here
    note: str = ""  # why the skeleton is shown, if it is


def reach(model: pin.Model, ee_frame_id: int) -> float:
    """A length scale of the arm: the sum of its joint offsets [m] (at least 0.1)."""
    total = sum(float(np.linalg.norm(model.jointPlacements[i].translation)) for i in range(1, model.njoints))
    total += float(np.linalg.norm(model.frames[ee_frame_id].placement.translation))
    return max(total, 0.1)


def skeleton_geometry(model: pin.Model, ee_frame_id: int, radius: Optional[float] = None) -> pin.GeometryModel:
    """Spheres at the joints and the end-effector frame, cylinders between them [radius m]."""
    import coal

    r = 0.02 * reach(model, ee_frame_id) if radius is None else radius
    gm = pin.GeometryModel()

    def add(name, joint, placement, shape, rgba):
        obj = pin.GeometryObject(name, joint, placement, shape)
        obj.meshColor = np.array(rgba, dtype=float)
        gm.addGeometryObject(obj)

    def segment(name, joint, p):
        length = float(np.linalg.norm(p))
        if length < 1e-6:
            return
        add(name, joint, pin.SE3(rotation_from_z(p / length), 0.5 * p), coal.Cylinder(0.6 * r, length), _GREY)

    for j in range(1, model.njoints):
        add(f"joint_{model.names[j]}", j, pin.SE3.Identity(), coal.Sphere(1.5 * r), _ORANGE)
        segment(f"link_to_{model.names[j]}", model.parents[j], model.jointPlacements[j].translation)
    frame = model.frames[ee_frame_id]
    segment(f"link_to_{frame.name}", frame.parentJoint, frame.placement.translation)
    add(f"frame_{frame.name}", frame.parentJoint, frame.placement, coal.Sphere(1.2 * r), _BLUE)
    return gm


def load_robot_geometry(urdf_path: str | Path, ee_frame: str, joints: Optional[Sequence[str]] = None,
                        locked: Optional[dict] = None) -> RobotGeometry:
    """The arm's model and visual geometry from a URDF file; meshes resolve through
    :func:`package_dirs`. ``joints`` and ``locked`` select the actuated joints as the
    config's ``robot`` section does. Without visual geometry (or with meshes that cannot
    be found) the arm is drawn as a skeleton (:func:`skeleton_geometry`)."""
    from ..guards import captured_stderr, readable_file
    from ..robot import lock_plan

    urdf_path = readable_file(urdf_path, "URDF file", "URDF", error=ViewerError)
    try:
        with captured_stderr(fds=(1, 2)):  # urdfdom's own lines stay off the terminal
            model = pin.buildModelFromUrdf(str(urdf_path))
    except Exception as exc:
        raise ViewerError(f"URDF {str(urdf_path)!r} does not parse: {str(exc).strip().splitlines()[:1]}") from None
    if not model.existFrame(ee_frame):
        raise ViewerError(f'frame "{ee_frame}" is not a frame of {urdf_path.name}')
    plan = lock_plan(model, joints, dict(locked or {}))
    note = ""
    try:
        with captured_stderr(fds=(1, 2)):
            visual = pin.buildGeomFromUrdf(model, str(urdf_path), pin.GeometryType.VISUAL,
                                           package_dirs=package_dirs(urdf_path))
    except Exception as exc:  # typically a mesh file that is not found
        visual = None
        note = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if plan is not None:
        if visual is not None:
            model, visual = pin.buildReducedModel(model, visual, *plan)
        else:
            model = pin.buildReducedModel(model, *plan)
    fid = frame_id(model, ee_frame)
    if visual is not None and visual.ngeoms > 0:
        return RobotGeometry(model, visual, fid, False)
    return RobotGeometry(model, skeleton_geometry(model, fid), fid, True, note or "the URDF has no visual geometry")
