"""The plant engines hpf_pin knows, and the optional MuJoCo package one of them needs.

Importing MuJoCo through :func:`require_mujoco` installs a quiet warning handler, unless the program set
its own (:func:`_quiet`).
"""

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
    if mujoco.get_mju_user_warning() is None:  # a handler the program set is kept
        mujoco.set_mju_user_warning(_quiet)
    return mujoco


def _quiet(text) -> None:
    """MuJoCo's warning handler here: the text is dropped. By default MuJoCo prints it and appends it to
    MUJOCO_LOG.TXT in the working directory; hpf_pin writes nothing it was not asked to, and its loop
    reports what MuJoCo warns of (a non-finite state, as a divergence; MjData.warning still counts them)."""
