"""The plant engines' registry and the optional MuJoCo package (hpf_pin.plants.engines)."""

from __future__ import annotations

import sys

import pytest

from hpf_pin.errors import ConfigError
from hpf_pin.plants.engines import ENGINES, require_mujoco, version_of


def test_engines_are_native_and_mujoco():
    assert ENGINES == ("native", "mujoco")


def test_without_mujoco_the_engine_is_one_line_saying_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` raises ImportError, as when not installed
    with pytest.raises(ConfigError) as info:
        require_mujoco()
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith("plant.engine: mujoco needs the mujoco package (>= 4.1, < 5), which is not installed")
    assert "pip install 'hpf_pin[mujoco]'" in text


@pytest.mark.parametrize("text, expected", [("4.1.0", (4, 1)), ("4.12.3rc1", (4, 12)), ("5.0", (5, 0)),
                                            ("3.2.7", (3, 2)), ("dev", (0, 0)), ("", (0, 0))])
def test_version_of_reads_major_and_minor(text, expected):
    assert version_of(text) == expected


def test_the_installed_mujoco_has_the_api_the_plant_uses():
    mujoco = pytest.importorskip("mujoco")
    assert require_mujoco() is mujoco
    assert (4, 1) <= version_of(mujoco.__version__) < (5, 0)
    spec = mujoco.MjSpec.from_string('<robot name="r"><link name="a"/></robot>')  # a URDF, through MjSpec
    assert hasattr(spec.compiler, "boundinertia") and hasattr(mujoco.MjSpec, "from_file")
    model = spec.compile()
    data = mujoco.MjData(model)
    assert hasattr(data, "M") and callable(mujoco.mj_fullM)
