"""Bad configs give errors that name the field, the value and what is allowed."""

from __future__ import annotations

import copy

import pytest
import yaml

from hpf_pin.config import load_config, parse_config
from hpf_pin.errors import ConfigError, FrameNotFound, ModelError
from hpf_pin.scenario import build_scenario
from hpf_pin.schema import safe_eval

from .conftest import CONFIGS

RAW = yaml.safe_load((CONFIGS / "paper_two_link.yaml").read_text())


def _build(mutate):
    d = copy.deepcopy(RAW)
    mutate(d)
    return build_scenario(parse_config(d, CONFIGS))


def test_expressions_are_evaluated_safely():
    assert safe_eval("-2*pi/3") == pytest.approx(-2.0943951023931953)
    assert safe_eval("sqrt(2)/2") == pytest.approx(0.7071067811865476)
    for bad in ("__import__('os')", "pi.real", "[1]", "1 if 1 else 2"):
        with pytest.raises(ValueError):
            safe_eval(bad)


def test_paper_preset_values():
    cfg = load_config(CONFIGS / "paper_two_link.yaml")
    assert cfg.robot.q0 == pytest.approx([1.0471975511965976, -2.0943951023931953])
    assert cfg.observer.K2 == 400.0 and cfg.controller.K_d == 200.0 and cfg.controller.robust.type == "sign"
    assert cfg.urdf_path().is_file()


def test_unknown_key_is_named():
    with pytest.raises(ConfigError, match=r"observer\.K3: unknown key"):
        _build(lambda d: d["observer"].update(K3=1.0))


def test_wrong_gain_shape_is_named():
    with pytest.raises(ConfigError, match=r"observer\.K1: expected a scalar or 2 values, got 3"):
        _build(lambda d: d["observer"].update(K1=[1, 2, 3]))


def test_wrong_trajectory_count_is_named():
    with pytest.raises(ConfigError, match=r"task\.position: expected 2 trajectories, got 1"):
        _build(lambda d: d["task"].update(position=[1.0]))


def test_bad_expression_is_named():
    with pytest.raises(ConfigError, match=r"robot\.q0\.0.*not a number"):
        _build(lambda d: d["robot"].update(q0=["pie/3", 0]))


def test_bad_enum_lists_choices():
    with pytest.raises(ConfigError, match=r"observer\.robust\.type.*'sign'.*'sat'"):
        _build(lambda d: d["observer"].update(robust={"type": "tanh"}))


def test_unknown_observer_type_lists_choices():
    with pytest.raises(ConfigError, match=r"observer.*'nno'"):
        _build(lambda d: d["observer"].update(type="kalman"))


def test_missing_urdf_is_named(tmp_path):
    with pytest.raises(ConfigError, match=r"robot\.urdf: file .*nowhere\.urdf"):
        _build(lambda d: d["robot"].update(urdf="nowhere.urdf"))


def test_unknown_frame_lists_frames():
    with pytest.raises(FrameNotFound, match=r'"tool0".*\bee\b'):
        _build(lambda d: d["robot"].update(ee_frame="tool0"))


def test_unknown_nominal_link_lists_links():
    with pytest.raises(ConfigError, match=r"nominal\.links\.link9.*link1"):
        _build(lambda d: d["nominal"]["links"].update(link9={"mass": 1.0}))


def test_urdf_resolves_relative_to_the_config_file(tmp_path):
    d = copy.deepcopy(RAW)
    d["robot"]["urdf"] = "arm.urdf"
    (tmp_path / "arm.urdf").write_text((CONFIGS.parent / "robots" / "two_link.urdf").read_text())
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(d))
    cfg = load_config(tmp_path / "c.yaml")
    assert cfg.urdf_path() == tmp_path / "arm.urdf"
    assert build_scenario(cfg).plant.robot.n == 2


def test_invalid_yaml_and_missing_file(tmp_path):
    (tmp_path / "bad.yaml").write_text("robot: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(tmp_path / "bad.yaml")
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(tmp_path / "none.yaml")


def test_model_errors_are_hpf_pin_errors():
    assert issubclass(FrameNotFound, ModelError) and issubclass(ModelError, ValueError)
