"""Nominal models from perturbed URDF parameters (edited with yourdfpy).

The plant uses the URDF as given (the *actual* arm). The controller and the observer use
a *nominal* arm: the same URDF with its inertial parameters (and optionally its joint
origins) changed. The edit is made on the XML with yourdfpy; Pinocchio then builds the
model from the edited text.
"""

from __future__ import annotations

import io
from typing import Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator

from .errors import ConfigError, ModelError

__all__ = ["LinkEdit", "JointEdit", "Perturbation", "perturb_urdf"]


def _vec3(v):
    if v is None:
        return v
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"must be 3 finite numbers, got {v!r}")
    return tuple(float(x) for x in a)


class LinkEdit(BaseModel):
    """Changes to one link's inertial block. Absolute values win over scales and shifts."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    mass: Optional[float] = Field(None, gt=0)  # [kg]
    mass_scale: Optional[float] = Field(None, gt=0)  # [-]
    com: Optional[tuple[float, float, float]] = None  # [m], in the link frame
    com_shift: Optional[tuple[float, float, float]] = None  # [m], added to the COM
    inertia_scale: Optional[float] = Field(None, ge=0)  # [-], scales the rotational inertia

    _v3 = field_validator("com", "com_shift", mode="before")(classmethod(lambda cls, v: _vec3(v)))


class JointEdit(BaseModel):
    """Changes to one joint's origin (a kinematic perturbation)."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    xyz: Optional[tuple[float, float, float]] = None  # [m], in the parent link frame
    xyz_shift: Optional[tuple[float, float, float]] = None  # [m]

    _v3 = field_validator("xyz", "xyz_shift", mode="before")(classmethod(lambda cls, v: _vec3(v)))


class Perturbation(BaseModel):
    """Per-link and per-joint edits; ``all_links`` applies first, then ``links``."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    all_links: Optional[LinkEdit] = None
    links: dict[str, LinkEdit] = Field(default_factory=dict)
    joints: dict[str, JointEdit] = Field(default_factory=dict)

    def is_identity(self) -> bool:
        return self.all_links is None and not self.links and not self.joints


def _load(xml: str):
    import yourdfpy

    try:
        return yourdfpy.URDF.load(io.BytesIO(xml.encode()), build_scene_graph=False, load_meshes=False,
                                  filename_handler=yourdfpy.filename_handler_null)
    except Exception as exc:
        raise ModelError(f"URDF does not parse: {exc}") from None


def _edit_link(link, edit: LinkEdit) -> None:
    inertial = link.inertial
    if inertial is None:
        return
    if edit.mass_scale is not None:
        inertial.mass = inertial.mass * edit.mass_scale
    if edit.mass is not None:
        inertial.mass = edit.mass
    origin = np.eye(4) if inertial.origin is None else np.array(inertial.origin, dtype=float)
    if edit.com_shift is not None:
        origin[:3, 3] += edit.com_shift
    if edit.com is not None:
        origin[:3, 3] = edit.com
    inertial.origin = origin
    if edit.inertia_scale is not None and inertial.inertia is not None:
        inertial.inertia = np.asarray(inertial.inertia, dtype=float) * edit.inertia_scale


def perturb_urdf(xml: str, perturbation: Perturbation) -> str:
    """Return the URDF text with ``perturbation`` applied."""
    if perturbation.is_identity():
        return xml
    urdf = _load(xml)
    link_map, joint_map = urdf.link_map, urdf.joint_map
    for name in perturbation.links:
        if name not in link_map:
            raise ConfigError(f"nominal.links.{name}: no link {name!r} in the URDF; links: {sorted(link_map)}")
    for name in perturbation.joints:
        if name not in joint_map:
            raise ConfigError(f"nominal.joints.{name}: no joint {name!r} in the URDF; joints: {sorted(joint_map)}")
    if perturbation.all_links is not None:
        for link in link_map.values():
            _edit_link(link, perturbation.all_links)
    for name, edit in perturbation.links.items():
        if link_map[name].inertial is None:
            raise ConfigError(f"nominal.links.{name}: link {name!r} has no inertial block to edit")
        _edit_link(link_map[name], edit)
    for name, edit in perturbation.joints.items():
        joint = joint_map[name]
        origin = np.eye(4) if joint.origin is None else np.array(joint.origin, dtype=float)
        if edit.xyz_shift is not None:
            origin[:3, 3] += edit.xyz_shift
        if edit.xyz is not None:
            origin[:3, 3] = edit.xyz
        joint.origin = origin
    out = urdf.write_xml_string()
    return out.decode() if isinstance(out, bytes) else out
