"""``hpf-pin init ROBOT --engine ENGINE``: the scenario's plant engine (docs/plants.md).

``native`` (the default) writes the scenario as before. ``mujoco`` writes ``plant.engine: mujoco`` with the
MuJoCo plant's surface: the compliant plate on the environment's spring (``contact: compliant``), touched by a
tool sphere of ``plants.build.TOOL_RADIUS``. Everything else, the gains included, is the native scenario's:
on the compliant plate the MuJoCo plant runs them as the native plant does (docs/plants.md), and init's check
runs on the engine the scenario names. ``contact: rigid`` is the user's edit; the comment says what it asks of
the gains.
"""

from __future__ import annotations

from typing import Optional

from .errors import ConfigError
from .plants.build import TOOL_RADIUS
from .plants.engines import ENGINES, require_mujoco

__all__ = ["read", "apply", "comments", "header", "flag"]


def read(engine: Optional[str]) -> str:
    """The engine ``--engine`` names ("native" without it); a ConfigError naming --engine, the value and the
    engines for an unknown one, and the one line saying what to install when MuJoCo is missing."""
    if engine is None:
        return "native"
    if engine not in ENGINES:
        raise ConfigError(f"--engine: {engine!r} is not one of {list(ENGINES)}")
    if engine == "mujoco":
        require_mujoco("--engine")
    return engine


def apply(data: dict, engine: str) -> dict:
    """The scenario mapping with the engine's plant fields (``data`` itself for the native plant)."""
    if engine == "native":
        return data
    plant = {"engine": engine, "contact": "compliant", "tool_radius": TOOL_RADIUS, **data["plant"]}
    return {**data, "plant": plant}


def comments(engine: str) -> dict:
    """Comments by dotted key for the engine's entries."""
    if engine == "native":
        return {}
    return {
        "plant.engine": "the arm integrated by MuJoCo, built from the same URDF text (docs/plants.md)",
        "plant.contact": ("a plate on the environment's spring, touched through a frictionless near-rigid contact; "
                          "rigid: a fixed surface with MuJoCo's default contact and friction plant.mu, which these "
                          "gains, designed for the spring, do not hold (docs/plants.md, the rigid surface)"),
        "plant.tool_radius": "[m] the tool sphere at the tool frame, the arm's only geom",
    }


def header(engine: str) -> str:
    """A sentence of the header (empty for the native plant)."""
    if engine == "native":
        return ""
    return (" MuJoCo integrates the arm (plant.engine: mujoco), the surface a plate on the same spring; init's "
            "check ran on it.")


def flag(engine: str) -> str:
    """The command line's ``--engine`` part (empty for the native plant)."""
    return "" if engine == "native" else f" --engine {engine}"
