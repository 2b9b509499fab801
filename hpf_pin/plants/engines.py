"""The plant engines hpf_pin knows, and the optional MuJoCo package one of them needs."""

from __future__ import annotations

import re

from ..errors import ConfigError

__all__ = ["ENGINES", "MUJOCO_RANGE", "require_mujoco", "version_of"]

ENGINES = ("native", "mujoco")
MUJOCO_RANGE = ((4, 1), (5, 0))  # the mujoco versions the MuJoCo plant is written for: >= 4.1, < 5
_INSTALL = "pip install 'hpf_pin[mujoco]' (scripts/setup.sh installs it)"


def version_of(text: str) -> tuple[int, int]:
    """(major, minor) of a version string such as "4.1.0" ((0, 0) when it does not start with them)."""
    found = re.match(r"(\d+)\.(\d+)", str(text))
    return (int(found[1]), int(found[2])) if found else (0, 0)


def require_mujoco(field: str = "plant.engine"):
    """The ``mujoco`` module; ConfigError naming ``field`` (one line saying what to install) when it is
    missing, or of a version the MuJoCo plant is not written for."""
    try:
        import mujoco
    except ImportError:
        raise ConfigError(f"{field}: mujoco needs the mujoco package (>= 4.1, < 5), which is not installed: "
                          f"{_INSTALL}") from None
    low, high = MUJOCO_RANGE
    found = getattr(mujoco, "__version__", "?")
    if not low <= version_of(found) < high:
        raise ConfigError(f"{field}: mujoco needs the mujoco package >= 4.1, < 5; version {found} is installed: "
                          f"{_INSTALL}")
    return mujoco
