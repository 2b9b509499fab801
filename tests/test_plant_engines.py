"""The plant engines' registry and the optional MuJoCo package (hpf_pin.plants.engines)."""

from __future__ import annotations

import sys

import numpy as np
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


# ------------------------------------------------------------------ plant.engine in a config
from hpf_pin.cli import main  # noqa: E402
from hpf_pin.config import load_config  # noqa: E402
from hpf_pin.plant import Plant  # noqa: E402
from hpf_pin.scenario import build_scenario  # noqa: E402
from hpf_pin.study.spec import run_id  # noqa: E402

from .conftest import CONFIGS  # noqa: E402
from .test_bad_input import FLAGS, LEAKS, write_config  # noqa: E402


def _one_error_line(status: int, capfd) -> str:
    err = capfd.readouterr().err
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hpf-pin: error: "), err
    assert not any(leak in err for leak in LEAKS), err
    return lines[0]


def test_native_is_the_default_and_builds_the_native_plant_itself(paper_cfg):
    assert paper_cfg.plant.engine == "native" and paper_cfg.plant.contact is None
    assert type(build_scenario(paper_cfg).plant) is Plant


def test_a_native_config_keeps_the_run_id_it_had_before_the_engines(paper_cfg):
    assert run_id(paper_cfg) == "b7874a44dd36a346"  # paper_two_link's id before plant.engine existed
    mujoco = paper_cfg.model_copy(update={"plant": paper_cfg.plant.model_copy(update={"engine": "mujoco"})})
    assert run_id(mujoco) != run_id(paper_cfg)


def test_mujoco_fields_without_the_mujoco_engine_are_one_line(tmp_path, capfd):
    cfg = write_config(tmp_path, {"plant.plate_mass": 0.01})
    line = _one_error_line(main(["run", cfg, *FLAGS, "--out", str(tmp_path / "o")]), capfd)
    assert line.endswith("plant.plate_mass: applies with engine: mujoco (the native plant's contact is the "
                         "environment's spring itself)")
    assert not (tmp_path / "o").exists()


def test_the_mujoco_engine_without_mujoco_installed_is_one_line_saying_what_to_install(tmp_path, capfd, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)
    cfg = write_config(tmp_path, {"plant.engine": "mujoco"})
    line = _one_error_line(main(["run", cfg, *FLAGS, "--out", str(tmp_path / "o")]), capfd)
    assert line == ("hpf-pin: error: plant.engine: mujoco needs the mujoco package (>= 4.1, < 5), which is not "
                    "installed: pip install 'hpf_pin[mujoco]' (scripts/setup.sh installs it)")
    assert not (tmp_path / "o").exists()


def test_the_mujoco_engine_refuses_a_stiffness_matrix_in_one_line(tmp_path, capfd):
    pytest.importorskip("mujoco")
    env = {"type": "stiffness", "K_e": [[2000.0, 0.0], [0.0, 0.0]], "X_e": [1.0, 0.0]}
    cfg = write_config(tmp_path, {"plant.engine": "mujoco", "environment": env})
    line = _one_error_line(main(["run", cfg, *FLAGS, "--out", str(tmp_path / "o")]), capfd)
    assert line == ("hpf-pin: error: environment.type: stiffness: plant.engine: mujoco needs a surface to touch "
                    "(environment.type: plane); a stiffness matrix has no geometry")


def test_the_mujoco_engine_runs_the_paper_preset_through_the_cli(tmp_path):
    pytest.importorskip("mujoco")
    from hpf_pin.plants.mujoco_plant import MujocoPlant

    cfg = load_config(CONFIGS / "paper_two_link.yaml", None)
    data = {"plant.engine": "mujoco", "plant.tool_radius": 0.01, "simulation.duration": 0.5,
            "simulation.settle_time": 0.2}
    path = write_config(tmp_path, data)
    sim = build_scenario(load_config(path))
    assert isinstance(sim.plant, MujocoPlant) and sim.plant.contact.tool_radius == 0.01
    assert np.allclose(sim.plant.viscous, cfg.plant.viscous) and sim.plant.substeps == cfg.plant.substeps
    assert main(["run", path, *FLAGS, "--out", str(tmp_path / "o")]) == 0
    log = np.load(tmp_path / "o" / "log.npz")
    assert np.all(log["F_e"][200:, 0] > 15.0)  # the paper's tool starts on the wall and presses 20 N


def test_a_comparison_run_may_set_its_own_plant_section_merged_over_the_shared_one():
    from hpf_pin.config import parse_comparison, read_config_data

    _, data = read_config_data(CONFIGS / "ur5_table.yaml")
    data["runs"] = [{"name": "native"}, {"name": "mujoco", "plant": {"engine": "mujoco", "tool_radius": 0.002}}]
    native, mujoco = parse_comparison(data, CONFIGS, "c.yaml").scenarios
    assert native.plant.engine == "native" and mujoco.plant.engine == "mujoco"
    assert mujoco.plant.tool_radius == 0.002
    assert mujoco.plant.viscous == native.plant.viscous and mujoco.plant.disturbance == native.plant.disturbance
    data["runs"][1]["plant"] = {"engine": "bullet"}
    with pytest.raises(ConfigError) as info:
        parse_comparison(data, CONFIGS, "c.yaml")
    assert "\n" not in str(info.value)
    assert str(info.value).startswith("c.yaml (run 'mujoco'): plant.engine: ")


@pytest.mark.parametrize("plant, message", [
    ({"engine": "mujoco", "mu": 0.5}, "plant.mu: applies with contact: rigid (the compliant plate's contact is "
                                      "frictionless)"),
    ({"engine": "mujoco", "contact": "rigid", "plate_mass": 0.01}, "plant.plate_mass: applies with contact: "
                                                                   "compliant (a rigid surface has no plate)"),
    ({"engine": "mujoco", "contact": "rigid", "mu": -1}, "plant.mu: "),
    ({"integrator": "implicit"}, "plant.integrator: 'implicit' applies with engine: mujoco (the native plant "
                                 "integrates with rk4 or semi_implicit)"),
    ({"integrator": "implicitfast"}, "plant.integrator: 'implicitfast' applies with engine: mujoco"),
])
def test_the_surfaces_own_fields_apply_to_their_surface(tmp_path, capfd, plant, message):
    cfg = write_config(tmp_path, {f"plant.{k}": v for k, v in plant.items()})
    line = _one_error_line(main(["run", cfg, *FLAGS, "--out", str(tmp_path / "o")]), capfd)
    assert message in line


@pytest.mark.parametrize("name, preset", [("compare_plants_ur5", "ur5_table"), ("compare_plants_panda", "panda_wall")])
def test_the_plant_comparisons_run_their_preset_on_three_plants(name, preset):
    from hpf_pin.config import load_comparison

    comp = load_comparison(CONFIGS / f"{name}.yaml")
    base = load_config(CONFIGS / f"{preset}.yaml")
    plants = [(s.plant.engine, s.plant.contact, s.plant.mu) for s in comp.scenarios]
    assert plants == [("native", None, None), ("mujoco", "compliant", None), ("mujoco", "rigid", 0.5)]
    for s in comp.scenarios:  # everything but the plant's engine and surface is the preset's
        assert s.controller == base.controller and s.observer == base.observer and s.task == base.task
        assert s.plant.viscous == base.plant.viscous and s.plant.disturbance == base.plant.disturbance
    native = build_scenario(comp.scenarios[0])
    assert isinstance(native.plant, Plant)  # the native run is the preset's own plant
    assert run_id(comp.scenarios[0].model_copy(update={"name": base.name})) == run_id(base)
