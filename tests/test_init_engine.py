"""``hpf-pin init ROBOT --engine mujoco`` (hpf_pin.init_engine): the MuJoCo plant's fields on the native scenario.

The written scenario is the native one with ``plant.engine: mujoco``, the compliant plate and the tool sphere;
its header gives the command; it builds a MuJoCo plant; an unknown engine, or the MuJoCo engine without the
package, is one line and writes nothing. The slow test runs the command for the UR5 and checks its printed
check and the written scenario against the native one's metrics.
"""

from __future__ import annotations

import contextlib
import io
import sys

import numpy as np
import pytest
import yaml

from hpf_pin.cli import main
from hpf_pin.config import parse_config
from hpf_pin.init import scenario_for
from hpf_pin.init_engine import apply, read
from hpf_pin.metrics import compute_metrics
from hpf_pin.plants.build import TOOL_RADIUS

from .conftest import TWO_LINK

pytest.importorskip("mujoco")

from hpf_pin.plants.mujoco_plant import MujocoPlant  # noqa: E402
from hpf_pin.scenario import build_scenario  # noqa: E402


def _cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def test_the_mujoco_scenario_is_the_native_one_on_the_mujoco_plant():
    native, mujoco = scenario_for(str(TWO_LINK)), scenario_for(str(TWO_LINK), engine="mujoco")
    assert mujoco.yaml_text.splitlines()[0].startswith(f"# Written by `hpf-pin init {TWO_LINK} --engine mujoco`")
    assert mujoco.data["plant"] == {"engine": "mujoco", "contact": "compliant", "tool_radius": TOOL_RADIUS,
                                    **native.data["plant"]}
    assert {k: v for k, v in mujoco.data.items() if k != "plant"} == {k: v for k, v in native.data.items()
                                                                       if k != "plant"}
    assert yaml.safe_load(mujoco.yaml_text) == mujoco.data
    assert "engine" not in native.data["plant"] and scenario_for(str(TWO_LINK), engine="native").data == native.data
    sim = build_scenario(parse_config(mujoco.data, ".", source="init"))
    assert isinstance(sim.plant, MujocoPlant) and sim.plant.contact.tool_radius == TOOL_RADIUS


def test_apply_leaves_a_native_scenario_alone_and_read_names_the_engines():
    data = {"plant": {"viscous": [1.0]}, "name": "x"}
    assert apply(data, "native") is data
    assert read(None) == "native" and read("mujoco") == "mujoco"


@pytest.mark.parametrize("engine, message", [
    ("bullet", "--engine: 'bullet' is not one of ['native', 'mujoco']"),
    ("mujoco", "--engine: mujoco needs the mujoco package (>= 4.1, < 5), which is not installed: "),
])
def test_a_bad_engine_is_one_line_and_writes_nothing(tmp_path, monkeypatch, engine, message):
    if engine == "mujoco":
        monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` raises ImportError
    code, _, err = _cli(["init", "ur5", "--engine", engine, "--out", str(tmp_path / "x.yaml")])
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and not (tmp_path / "x.yaml").exists()
    assert lines[0].startswith(f"hpf-pin: error: {message}")


@pytest.mark.slow
def test_init_ur5_on_mujoco_passes_its_check_and_runs_as_the_native_scenario(tmp_path):
    out = tmp_path / "ur5_mujoco.yaml"
    code, text, _ = _cli(["init", "ur5", "--engine", "mujoco", "--out", str(out)])
    assert code == 0 and "closed-loop spectral radius" in text and "init's check passed" in text
    data = yaml.safe_load(out.read_text())
    assert data["plant"]["engine"] == "mujoco" and data["plant"]["contact"] == "compliant"
    metrics = {}
    for engine in ("mujoco", "native"):
        plant = dict(data["plant"]) if engine == "mujoco" else {k: v for k, v in data["plant"].items()
                                                                if k not in ("engine", "contact", "tool_radius")}
        cfg = parse_config({**data, "plant": plant, "simulation": {**data["simulation"], "duration": 6.0}},
                           tmp_path, source=engine)
        metrics[engine] = compute_metrics(build_scenario(cfg).run())
    for key in ("rms_force_error", "rms_position_error"):
        assert np.isclose(metrics["mujoco"][key], metrics["native"][key], rtol=0.05), key
