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


# ------------------------------------------------------------ extends
def _write(path, text: str):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_extends_merges_mappings_and_replaces_lists_and_scalars(tmp_path):
    from hpf_pin.config import _read_yaml

    _write(tmp_path / "base.yaml", "a: {x: 1, y: {p: 2, q: 3}, l: [1, 2, 3]}\nb: 4\nc: {type: one, k: 5}\n"
                                   "d: {type: one, k: 6}\n")
    own = _write(tmp_path / "own.yaml", "extends: base.yaml\na: {y: {q: 30}, l: [9]}\nb: [4]\n"
                                        "c: {type: one, m: 7}\nd: {type: two, n: 8}\ne: 9\n")
    _, data = _read_yaml(own, None)
    assert data == {"a": {"x": 1, "y": {"p": 2, "q": 30}, "l": [9]}, "b": [4],
                    "c": {"type": "one", "k": 5, "m": 7},  # same type: merged
                    "d": {"type": "two", "n": 8},  # another type: replaced
                    "e": 9}
    _, data = _read_yaml(own, {"a.x": 10, "f.g": 11})  # overrides come last
    assert data["a"]["x"] == 10 and data["a"]["y"] == {"p": 2, "q": 30} and data["f"] == {"g": 11}


def test_extends_chains_and_rebases_the_base_urdf(tmp_path):
    """c extends b (in another folder) extends the paper preset; robot.urdf still finds the file."""
    paper = CONFIGS / "paper_two_link.yaml"
    _write(tmp_path / "lib" / "b.yaml", f"extends: {paper}\nname: b\nobserver: {{K1: 20.0}}\n")
    c = _write(tmp_path / "c.yaml", "extends: lib/b.yaml\nname: c\ncontroller: {K_d: 150.0}\n")
    cfg = load_config(c)
    ref = load_config(paper)
    assert cfg.name == "c" and cfg.observer.K1 == 20.0 and cfg.controller.K_d == 150.0
    assert cfg.observer.K2 == ref.observer.K2 and cfg.task == ref.task
    assert cfg.urdf_path() == ref.urdf_path()
    assert build_scenario(cfg).plant.robot.n == 2


def test_extends_cycle_is_named(tmp_path):
    a = _write(tmp_path / "a.yaml", "extends: b.yaml\nname: a\n")
    _write(tmp_path / "b.yaml", "extends: ./a.yaml\nname: b\n")
    with pytest.raises(ConfigError, match=r"extends: './a.yaml' makes a cycle: .*a\.yaml -> .*b\.yaml -> .*a\.yaml"):
        load_config(a)
    me = _write(tmp_path / "me.yaml", "extends: me.yaml\n")
    with pytest.raises(ConfigError, match=r"me\.yaml: extends: 'me.yaml' makes a cycle"):
        load_config(me)


def test_extends_missing_or_bad_base_is_named(tmp_path):
    own = _write(tmp_path / "own.yaml", "extends: nowhere/base.yaml\nname: x\n")
    with pytest.raises(ConfigError, match=r"own\.yaml: extends: 'nowhere/base.yaml': file .*nowhere/base\.yaml"
                                          r".* does not exist"):
        load_config(own)
    _write(tmp_path / "own.yaml", "extends: [a.yaml, b.yaml]\n")
    with pytest.raises(ConfigError, match=r"extends: must be the path of a YAML file"):
        load_config(own)
    _write(tmp_path / "list.yaml", "- 1\n")
    _write(tmp_path / "own.yaml", "extends: list.yaml\n")
    with pytest.raises(ConfigError, match=r"extends: 'list.yaml': the top level of .* must be a mapping"):
        load_config(own)


# The presets written as differences from the paper's: what each changes (section.field: value).
_PRESET_DIFFERENCES = {
    "paper_two_link_smooth.yaml": {
        "name": "paper_two_link_smooth",
        "observer.robust": {"type": "sat", "phi": 1e-3},
        "controller.robust": {"type": "sat", "phi": 1e-2},
    },
    "two_link_tuned.yaml": {
        "name": "two_link_tuned",
        "observer.gamma": 500.0, "observer.robust": {"type": "sat", "phi": 1e-3}, "observer.rbf.width": 3.0,
        "controller.gamma": 500.0, "controller.robust": {"type": "sat", "phi": 1e-2}, "controller.rbf.width": 3.0,
    },
}
# The comparisons: (run, observer type, controller type), all on the paper's scenario with 4 substeps.
_COMPARISON_RUNS = {
    "paper_case1.yaml": [("HGO+IHPFC", "hgo", "ihpfc"), ("HGO+NNBRHFPC", "hgo", "nnbrhfpc"),
                         ("NNO+HPFTC", "nno", "hpftc")],
    "paper_case2.yaml": [("NNO+NNAHPFC", "nno", "nnahpfc"), ("NNO+NNBRHFPC", "nno", "nnbrhfpc"),
                         ("NNO+HPFTC", "nno", "hpftc")],
    "compare_observers.yaml": [("ORACLE+HPFTC", "oracle", "hpftc"), ("FD+HPFTC", "fd", "hpftc"),
                               ("HGO+HPFTC", "hgo", "hpftc"), ("NNO+HPFTC", "nno", "hpftc")],
}


def _patched(data: dict, changes: dict) -> dict:
    out = copy.deepcopy(data)
    for key, value in changes.items():
        *parents, last = key.split(".")
        node = out
        for p in parents:
            node = node[p]
        node[last] = value
    return out


def _without(data: dict, *keys: str) -> dict:
    return {k: v for k, v in data.items() if k not in keys}


@pytest.mark.parametrize("name", sorted(_PRESET_DIFFERENCES))
def test_preset_is_the_paper_preset_and_its_differences(name):
    paper = load_config(CONFIGS / "paper_two_link.yaml").model_dump()
    cfg = load_config(CONFIGS / name)
    expected = _patched(paper, _PRESET_DIFFERENCES[name])
    assert _without(cfg.model_dump(), "description") == _without(expected, "description")
    assert cfg.description and cfg.description != paper["description"]


@pytest.mark.parametrize("name", sorted(_COMPARISON_RUNS))
def test_comparison_is_the_paper_scenario_and_its_runs(name):
    from hpf_pin.config import load_comparison

    paper = load_config(CONFIGS / "paper_two_link.yaml").model_dump()
    cmp = load_comparison(CONFIGS / name)
    assert cmp.name == name.removesuffix(".yaml")
    assert [(s.name, s.observer.type, s.controller.type) for s in cmp.scenarios] == _COMPARISON_RUNS[name]
    for run, scenario in zip(cmp.runs, cmp.scenarios, strict=True):
        got = scenario.model_dump()
        assert got["description"] == (run.description or cmp.description)
        expected = _patched(paper, {"name": run.name, "plant.substeps": 4})
        for key in ("observer", "controller"):
            if getattr(run, key) is not None:  # the run's own, as written in the file
                expected[key] = getattr(run, key).model_dump()
        assert _without(got, "description") == _without(expected, "description")
    if name == "paper_case1.yaml":
        hgo, ihpfc = cmp.scenarios[0].observer, cmp.scenarios[0].controller
        assert (hgo.alpha1, hgo.alpha2, hgo.eps, hgo.model_term) == (3.0, 2.0, 0.002, False)
        assert (ihpfc.gamma_delta, ihpfc.delta_max, ihpfc.K_f) == (200.0, 50.0, 1.0)
    if name == "paper_case2.yaml":
        nna = cmp.scenarios[0].controller
        assert (nna.F_W, nna.G_V, nna.kappa, nna.K_z, nna.hidden, nna.K_f) == (100.0, 100.0, 0.02, 5.0, 10, 0.0)
