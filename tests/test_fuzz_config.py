"""Property-based fuzz of the config loader: whatever the input, only hpf_pin's own errors.

Random YAML trees, mutations of the shipped presets (configs/*.yaml) and character-level
edits of their text go through the loader (and, when they validate, the scenario
builder, without running). Any exception other than an HpfPinError is a failure. The
examples are derandomized, so CI sees the same ones every time; their counts add up to
:data:`CONFIG_EXAMPLES`.
"""

from __future__ import annotations

import copy
import shutil

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pydantic import BaseModel

from hpf_pin import config as C
from hpf_pin import methods as Mth
from hpf_pin.config import parse_comparison, parse_config
from hpf_pin.configio import load_yaml_text
from hpf_pin.errors import HpfPinError
from hpf_pin.scenario import build_scenario

from .conftest import CONFIGS, ROOT

TREES, MUTATIONS, TEXTS = 300, 500, 300  # examples of each fuzz
CONFIG_EXAMPLES = TREES + MUTATIONS + TEXTS
FUZZ = dict(deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck))


def _keys() -> list[str]:
    """Every field name of every config model (so random trees hit real keys)."""
    models = [v for mod in (C, Mth) for v in vars(mod).values()
              if isinstance(v, type) and issubclass(v, BaseModel) and v.__module__.startswith("hpf_pin")]
    return sorted({k for m in models for k in m.model_fields})


NASTY = ["auto", "limits", "pi/3", "-2*pi/3", "2**10000", "9**9**9", "1/0", "sqrt(-1)", "(-8)**(1/3)", "1e400",
         "nan", "-inf", ".inf", "__import__('os')", "", " ", "../../x", "/abs", "a/b", "x" * 300, "\x00", "sign",
         "sat", "nno", "hgo", "fd", "oracle", "hpftc", "ihpfc", "nnbrhfpc", "nnahpfc", "raibert_craig", "plane",
         "stiffness", "constant", "sine", "ramp", "triangle", "exp_rise", "piecewise_linear", "ee", "link1",
         "joint1", "1" * 400, "diagonal", "grid", "random", "ranges", "rk4", "semi_implicit", "contact", "pose",
         "x", "y", "z", "ur5", "two_link.urdf", "../robots/two_link.urdf", "1e-300", "10**308", "sin(1e308)"]
SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.integers(-3, 30),
                    st.floats(allow_nan=True, allow_infinity=True), st.floats(-1e4, 1e4), st.text(max_size=12),
                    st.sampled_from(NASTY))
NUMBERS = st.one_of(st.sampled_from([0, -1, 1, 2, 0.5, -0.0, 1e-12, 1e-300, 1e12, 1e300, 7, 100, 10000, True, "auto",
                                     "pi", "-pi/2", "1e400", ".nan"]), st.floats(-1e6, 1e6), st.integers(-5, 50))
KEYS = st.one_of(st.sampled_from(_keys()), st.text(max_size=8), st.integers(-2, 2))
TREE = st.recursive(SCALARS, lambda ch: st.lists(ch, max_size=5) | st.dictionaries(KEYS, ch, max_size=5),
                    max_leaves=25)


def _check(data, base=CONFIGS) -> None:
    """Parse (and build, if it validates) a config mapping; only HpfPinError may come out."""
    try:
        if isinstance(data, dict) and "runs" in data:
            cfgs = parse_comparison(data, base).scenarios
        else:
            cfgs = [parse_config(data, base)]
        for cfg in cfgs:
            build_scenario(cfg)
    except HpfPinError:
        pass


# ------------------------------------------------------------------ random trees
@settings(max_examples=TREES, **FUZZ)
@given(st.dictionaries(st.sampled_from(["name", "robot", "nominal", "environment", "plant", "task", "observer",
                                        "controller", "simulation", "runs", "extends"]) | KEYS, TREE, max_size=8))
def test_random_trees_give_config_errors_only(data):
    _check(data)


# ------------------------------------------------------------------ preset mutations
def _presets() -> dict[str, dict]:
    from hpf_pin.config import _read_yaml

    return {p.name: _read_yaml(p, None)[1] for p in sorted(CONFIGS.glob("*.yaml"))}


PRESETS = _presets()


@st.composite
def mutated_preset(draw):
    """A preset with 1 to 3 values replaced, removed, added, wrapped in a list or emptied."""
    data = copy.deepcopy(PRESETS[draw(st.sampled_from(sorted(PRESETS)))])
    for _ in range(draw(st.integers(1, 3))):
        node, key = data, None
        while True:  # walk down to a random place
            keys = list(node) if isinstance(node, dict) else list(range(len(node)))
            if not keys:
                break
            key = draw(st.sampled_from(keys))
            child = node[key]
            if not isinstance(child, (dict, list)) or not child or draw(st.integers(0, 4)) == 0:
                break
            node = child
        if key is None:
            continue
        op = draw(st.sampled_from(["replace", "scalar", "number", "number", "delete", "add", "wrap", "empty"]))
        if op == "number":  # the same shape, another value: these reach the scenario builder
            node[key] = draw(NUMBERS)
        elif op == "replace":
            node[key] = draw(TREE)
        elif op == "scalar":
            node[key] = draw(SCALARS)
        elif op == "delete":
            del node[key]
        elif op == "add" and isinstance(node, dict):
            node[draw(KEYS)] = draw(TREE)
        elif op == "add":
            node.append(draw(TREE))
        elif op == "wrap":
            node[key] = [node[key]]
        else:
            node[key] = type(node[key])() if isinstance(node[key], (dict, list)) else None
    return data


@settings(max_examples=MUTATIONS, **FUZZ)
@given(mutated_preset())
def test_mutated_presets_give_config_errors_only(data):
    _check(data)


# ------------------------------------------------------------------ text edits
@pytest.fixture(scope="module")
def config_copy(tmp_path_factory):
    """configs/ and robots/ copied side by side, so relative paths and extends: resolve."""
    root = tmp_path_factory.mktemp("fuzz")
    shutil.copytree(CONFIGS, root / "configs")
    shutil.copytree(ROOT / "robots", root / "robots")
    return root / "configs"


TEXT = {p.name: p.read_text() for p in sorted(CONFIGS.glob("*.yaml"))}
SNIPPETS = [":", ": ", "-", "- ", "[", "]", "{", "}", ",", "&a ", "*a", "*b", "!!python/object:os.system ", "!!binary ",
            "\t", "'", '"', "#", "\n", "\n  ", "<<: *a\n", "? ", "|", ">", "%YAML 1.1\n", "---\n", "...\n", "~",
            "name: x\n", "robot:\n", "  q0: [1, 2]\n", "yes", "no", "0x1F", "1e400", ".nan", "2**10000", "\x00",
            "\ufeff", "é"]


@st.composite
def edited_text(draw):
    text = TEXT[draw(st.sampled_from(sorted(TEXT)))]
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = min(len(text), i + draw(st.integers(0, 12)))
        new = draw(st.sampled_from(SNIPPETS) | st.text(max_size=4))
        text = text[:i] + new + text[j:]
    return text


@settings(max_examples=TEXTS, **FUZZ)
@given(edited_text())
def test_edited_preset_text_gives_config_errors_only(config_copy, text):
    from hpf_pin.config import load_comparison

    path = config_copy / "fuzzed.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        for cfg in load_comparison(path).scenarios:
            build_scenario(cfg)
    except HpfPinError:
        pass


def test_yaml_reader_takes_only_what_it_can_say():
    for text, words in [("a: 1\na: 2\n", "given twice"), ("a: &a [*a]\n", "refers to itself"),
                        ("a: " + "[" * 300 + "]" * 300, "levels deep"), ("a: [1\n", "not valid YAML"),
                        ("a: !!python/object:os.system x\n", "not valid YAML")]:
        with pytest.raises(HpfPinError, match=words):
            load_yaml_text(text, "t.yaml")
    assert load_yaml_text("base: &b {x: 1}\nown:\n  <<: *b\n  x: 2\n", "t.yaml") == {"base": {"x": 1},
                                                                                   "own": {"x": 2}}
    assert yaml.safe_load("a: 1") == load_yaml_text("a: 1", "t.yaml")
