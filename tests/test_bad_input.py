"""Bad input at the command line: exit status 2, one stderr line, our own words, no traceback.

Each case builds a command (and the files it points at) in a fresh folder, runs
``main(argv)`` and checks the status, that stderr is exactly one line
``hpf-pin: error: <field>: <value>: <what is allowed>`` naming what the case names,
and that no traceback, pydantic wording or urdfdom output got through (``capfd`` sees
what C++ code writes to file descriptor 2, too). Nothing is run or written before the
error.
"""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from hpf_pin.cli import main

from .conftest import CONFIGS, TWO_LINK

RAW = yaml.safe_load((CONFIGS / "paper_two_link.yaml").read_text())
RAW["robot"]["urdf"] = str(TWO_LINK)
URDF = TWO_LINK.read_text()
FLAGS = ["--no-progress", "--no-figure", "--no-check"]
DELETE = object()
LEAKS = ("Traceback", "Input should", "function-after", "function-before", "literal[", "pydantic", "Value error",
         "Field required", "urdf_parser", "\nError:", "ErrorID")


# ------------------------------------------------------------------ building the cases
def _set(d: dict, dotted: str, value) -> None:
    keys = dotted.split(".")
    for k in keys[:-1]:
        d = d[int(k)] if isinstance(d, list) else d.setdefault(k, {})
    if value is DELETE:
        del d[keys[-1]]
    elif isinstance(d, list):
        d[int(keys[-1])] = value
    else:
        d[keys[-1]] = value


def write_config(tmp: Path, values: dict | None = None, base: dict | None = None, name: str = "c.yaml") -> str:
    d = copy.deepcopy(RAW if base is None else base)
    for k, v in (values or {}).items():
        _set(d, k, v)
    (tmp / name).write_text(yaml.safe_dump(d, sort_keys=False))
    return str(tmp / name)


def run(values: dict | None = None, *extra: str):
    """``hpf-pin run`` of the paper preset with ``values`` set (dotted paths)."""
    return lambda tmp, saved: ["run", write_config(tmp, values), *FLAGS, "--out", str(tmp / "o"), *extra]


def run_text(text: str, encoding: str = "utf-8"):
    def build(tmp, saved):
        (tmp / "c.yaml").write_bytes(text.encode(encoding, "surrogatepass") if isinstance(text, str) else text)
        return ["run", str(tmp / "c.yaml"), *FLAGS, "--out", str(tmp / "o")]
    return build


def run_appended(text: str):
    """The paper preset as YAML text, with ``text`` appended (a key given again, an alias...)."""
    return run_text(yaml.safe_dump(RAW, sort_keys=False) + text)


def run_urdf(old: str, new: str, values: dict | None = None):
    """The paper preset on a two-link URDF with ``old`` replaced by ``new``."""
    def build(tmp, saved):
        if isinstance(new, bytes):
            (tmp / "arm.urdf").write_bytes(new)
        else:
            (tmp / "arm.urdf").write_text(URDF.replace(old, new) if old else new)
        return run({"robot.urdf": str(tmp / "arm.urdf"), **(values or {})})(tmp, saved)
    return build


def command(*argv: str):
    """A fixed command; ``{tmp}``, ``{saved}``, ``{cfg}``, ``{file}`` are filled in."""
    def build(tmp, saved):
        (tmp / "file.txt").write_text("a file\n")
        cfg = write_config(tmp, {"simulation.duration": 0.05, "simulation.settle_time": 0.0})
        return [a.format(tmp=tmp, saved=saved, cfg=cfg, file=tmp / "file.txt") for a in argv]
    return build


def view(edit, version: int = 1):
    """``hpf-pin view --html`` of a copy of the saved run, edited by ``edit(folder)``; as a folder of format
    ``version`` 1 (no hashes: what each file's reader says is tested) or 2 (as written now)."""
    def build(tmp, saved):
        import shutil

        d = tmp / "saved"
        shutil.copytree(saved, d)
        if version == 1:
            info = json.loads((d / "run.json").read_text())
            info.update(format_version=1, files=["run.json"] + [e["name"] for e in info["files"]])
            (d / "run.json").write_text(json.dumps(info))
        edit(d)
        return ["view", str(d), "--html", str(tmp / "page.html")]
    return build


def _log(d: Path, **arrays):
    z = dict(np.load(d / "log.npz"))
    z.update(arrays)
    np.savez(d / "log.npz", **z)


def _rows(d: Path, key: str, k: int):
    z = dict(np.load(d / "log.npz"))
    _log(d, **{key: z[key][:k]})


def compare(runs: list, values: dict | None = None, *extra: str):
    def build(tmp, saved):
        base = copy.deepcopy(RAW)
        base["runs"] = runs
        return ["compare", write_config(tmp, values, base), "--workers", "1", "--out", str(tmp / "o"), *extra]
    return build


BILLION = "".join(f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 9)}]\n" for i in range(1, 10))
INERTIA = '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
MASS2 = '<mass value="8"/>'

CASES = [
    # numbers: expressions that overflow, divide by zero or leave the reals; non-finite values
    ("expr-2**10000", run({"controller.K_pp": "2**10000"}), ["controller.K_pp", "'2**10000'", "exponent"]),
    ("expr-9**9**9", run({"controller.K_pp": "9**9**9"}), ["controller.K_pp", "exponent"]),
    ("expr-1/0", run({"controller.K_pp": "1/0"}), ["controller.K_pp", "divides by zero"]),
    ("expr-1/0-in-q0", run({"robot.q0": ["1/0", 0]}), ["robot.q0.0", "divides by zero"]),
    ("expr-complex", run({"observer.K1": "(-8)**(1/3)"}), ["observer.K1", "not a real number"]),
    ("expr-sqrt-neg", run({"simulation.dt": "sqrt(-1)"}), ["simulation.dt", "not a real number"]),
    ("expr-1e400", run({"environment.stiffness": "1e400"}), ["environment.stiffness", "finite"]),
    ("expr-overflow-product", run({"plant.viscous": "1e300*1e300"}), ["plant.viscous", "finite"]),
    ("expr-too-long", run({"controller.K_fp": "1+" * 150 + "1"}), ["controller.K_fp", "at most 200 characters"]),
    ("expr-import", run({"controller.K_fp": "__import__('os')"}), ["controller.K_fp", "not a number"]),
    ("expr-attribute", run({"robot.q0": ["pi.real", 0]}), ["robot.q0.0", "not a number"]),
    ("yaml-inf", run({"robot.q0": [float("inf"), 0]}), ["robot.q0.0", "inf", "finite"]),
    ("yaml-nan", run({"environment.stiffness": float("nan")}), ["environment.stiffness", "finite"]),
    ("yaml-huge-int", run({"controller.K_pp": 10 ** 400}), ["controller.K_pp", "too large"]),
    # numbers are numbers, booleans are booleans
    ("bool-K_pp", run({"controller.K_pp": True}), ["controller.K_pp: true: expected a number, a list of numbers, "
                                                   "or 'auto'"]),
    ("bool-in-list", run({"robot.q0": [True, 0]}), ["robot.q0.0: true", "not true/false"]),
    ("bool-duration", run({"simulation.duration": False}), ["simulation.duration: false"]),
    ("bool-substeps", run({"plant.substeps": True}), ["plant.substeps: true: expected a whole number"]),
    ("bool-nodes", run({"controller.rbf.nodes": True}), ["controller.rbf.nodes: true"]),
    ("bool-gravity", run({"robot.gravity": [0, True, 0]}), ["robot.gravity.1: true"]),
    ("number-as-flag", run({"environment.unilateral": 1}), ["environment.unilateral: 1: expected true or false"]),
    ("float-substeps", run({"plant.substeps": 2.5}), ["plant.substeps: 2.5: expected a whole number"]),
    # YAML: duplicate keys, aliases, nesting, encodings, tags
    ("dup-top-key", run_appended("name: again\n"), ["name: given twice (lines", "a key may appear only once"]),
    ("dup-nested-key", run_text("controller:\n  type: hpftc\n  K_pp: 1\n  K_pp: 2\n"),
     ["controller.K_pp: given twice (lines 3 and 4)"]),
    ("billion-laughs", run_text("l0: &l0 [x, x, x, x, x, x, x, x, x]\n" + BILLION), ["expand to more than 1,000,000"]),
    ("recursive-alias", run_text("a: &a [*a]\n"), ["a.0", "refers to itself"]),
    ("deep-nesting", run_text("a: " + "[" * 2000 + "]" * 2000 + "\n"), ["levels deep"]),
    ("not-yaml", run_text("robot: [1, 2\n"), ["not valid YAML"]),
    ("control-char", run_text("name: a\x01b\n"), ["not valid YAML"]),
    ("python-tag", run_text("name: !!python/object/apply:os.system [ls]\n"), ["not valid YAML"]),
    ("not-utf8", run_text(b"name: \xff\xfe\n"), ["not a text (UTF-8) file"]),
    ("top-is-list", run_text("- 1\n- 2\n"), ["the top level must be a mapping, got list"]),
    ("empty-file", run_text(""), ["the top level must be a mapping"]),
    ("base_dir-key", run({"base_dir": "/etc"}), ["base_dir: unknown key"]),
    ("extends-cycle", run_text("extends: c.yaml\n"), ["extends: 'c.yaml' makes a cycle"]),
    ("extends-missing", run_text("extends: nowhere.yaml\n"), ["extends: 'nowhere.yaml': file"]),
    ("extends-nul", run_text("extends: \"a\\0b.yaml\"\n"), ["extends:", "not a usable path"]),
    ("extends-not-mapping", run_text("extends: [a]\n"), ["extends: must be the path of a YAML file"]),
    ("extends-a-folder", run_text("extends: .\n"), ["extends: '.': file", "is a folder, not a config file"]),
    # the config's structure, in our words with the config path of the field
    ("unknown-key", run({"controller.K_dd": 1}), ["controller.K_dd: unknown key; allowed keys: type, K_pp"]),
    ("unknown-top-key", run({"simulaton": {}}), ["simulaton: unknown key; allowed keys: name, description"]),
    ("stiffness-negative", run({"environment.stiffness": -5}), ["environment.stiffness: -5.0: must be > 0"]),
    ("stiffness-text", run({"environment.stiffness": "abc"}), ["environment.stiffness: 'abc': not a number"]),
    ("stiffness-env-X_e", run({"environment": {"type": "stiffness", "K_e": [[2000, 0], [0, 0]], "X_e": [1, 0, 0]}}),
     ["environment.X_e: [1.0, 0.0, 0.0]: expected 2 values"]),
    ("stiffness-env-ragged", run({"environment": {"type": "stiffness", "K_e": [[2000, 0], [0]], "X_e": [1, 0]}}),
     ["environment.K_e", "rows have different lengths"]),
    ("gravity-2-values", run({"robot.gravity": [0, -9.8]}), ["robot.gravity: [0, -9.8]: expected 3 numbers, got 2"]),
    ("robot-null", run({"robot": None}), ["robot: null: expected a mapping"]),
    ("observer-type", run({"observer.type": "kalman"}),
     ["observer.type: 'kalman': expected one of 'nno', 'hgo', 'fd', 'oracle'"]),
    ("observer-no-type", run({"observer.type": DELETE}), ["observer.type: missing: expected one of 'nno'"]),
    ("robust-type", run({"observer.robust": {"type": "tanh"}}),
     ["observer.robust.type: 'tanh': expected 'sign' or 'sat'"]),
    ("robust-phi", run({"controller.robust": {"type": "sat", "phi": -1}}),
     ["controller.robust.phi: -1: expected a number > 0 or 'auto'"]),
    ("K_d-ragged", run({"controller.K_d": [[1, 2], [3]]}), ["controller.K_d", "rows have different lengths"]),
    ("K_d-dict", run({"controller.K_d": {"a": 1}}), ["controller.K_d: {'a': 1}: expected a number"]),
    ("v_range-1", run({"controller.rbf": {"layout": "ranges", "v_range": [1]}}),
     ["controller.rbf.v_range: [1]: expected a [low, high] pair"]),
    ("q_ranges-word", run({"controller.rbf": {"layout": "ranges", "q_ranges": "joint"}}),
     ["controller.rbf.q_ranges: 'joint': expected a list of [low, high] pairs, 'limits', or 'auto'"]),
    ("sine-two-rates", run({"task.force": [{"type": "sine", "amplitude": 1, "omega": 1, "frequency": 1}]}),
     ["task.force.0: give exactly one of omega"]),
    ("trajectory-type", run({"task.force": [{"type": "zigzag"}]}), ["task.force.0.type: 'zigzag': expected one of"]),
    ("trajectory-field", run({"task.position.1.rate": -1}), ["task.position.1.rate: -1.0: must be > 0"]),
    ("q0-text", run({"robot.q0": "pi"}), ["robot.q0: 'pi': expected a list of numbers"]),
    ("q0-count", run({"robot.q0": [0, 0, 0]}), ["robot.q0: expected a scalar or 2 values, got 3"]),
    ("task-axes", run({"robot.task_axes": ["x", "w"]}), ["robot.task_axes.1: 'w': expected 'x', 'y' or 'z'"]),
    ("urdf-and-name", run({"robot.name": "ur5"}), ["robot: give exactly one of urdf"]),
    ("comparison-in-run", run({"runs": [{"name": "a"}]}), ["this is a comparison config"]),
    ("inspect-bare-robot", lambda tmp, saved: ["inspect", run_text("robot:\n")(tmp, saved)[1]],
     ["robot: null: expected a mapping", "environment: missing: required"]),
    ("inspect-bad-gravity", lambda tmp, saved: ["inspect", run({"robot.gravity": [0, -9.8]})(tmp, saved)[1]],
     ["robot.gravity: [0, -9.8]: expected 3 numbers"]),
    ("runs-not-a-list", compare("a"), ["runs: 'a': expected a list"]),
    ("run-override-unknown", compare([{"name": "a", "controller": {"type": "hpftc", "K_dd": 1}}]),
     ["runs.0.controller.K_dd: unknown key"]),
    ("compare-duration-1e9", compare([{"name": "a"}], None, "--duration", "1e9"), ["simulation.duration: 1e+09"]),
    # nominal perturbations: the same expression and finiteness checks as every number
    ("nominal-mass-inf", run({"nominal.links.link1.mass": float("inf")}),
     ["nominal.links.link1.mass: inf: expected a finite number"]),
    ("nominal-mass-negative", run({"nominal.links.link1.mass": "-2*4"}),
     ["nominal.links.link1.mass: '-2*4': must be > 0"]),
    ("nominal-mass-bool", run({"nominal.links.link1.mass": True}), ["nominal.links.link1.mass: true"]),
    ("nominal-com-2", run({"nominal.links.link1.com": [1, 0]}),
     ["nominal.links.link1.com: [1, 0]: expected 3 numbers"]),
    ("nominal-com-dict", run({"nominal.links.link1.com": {"x": 1}}), ["nominal.links.link1.com", "expected 3 numbers"]),
    ("nominal-xyz-nan", run({"nominal.joints.joint2.xyz": [float("nan"), 0, 0]}), ["nominal.joints.joint2.xyz.0: nan"]),
    ("nominal-scale-text", run({"nominal.all_links": {"inertia_scale": "x"}}), ["nominal.all_links.inertia_scale"]),
    ("nominal-unknown-link", run({"nominal.links.link9": {"mass": 1}}), ["nominal.links.link9", "link1"]),
    ("nominal-massless", run({"nominal.links.link1.mass": 1e-300, "nominal.links.link2.mass": 1e-300}),
     ["nominal: M(q0) has smallest eigenvalue", "positive definite"]),
    # the run: period, window, size
    ("dt-above-duration", run({"simulation.dt": 20.0}), ["simulation.dt: 20: the control period must be smaller "
                                                         "than the duration (10 s)"]),
    ("dt-equals-duration", run({"simulation.dt": 10.0}), ["simulation.dt: 10"]),
    ("dt-1e-9", run({"simulation.dt": 1e-9}), ["simulation.duration: 10", "1e+10 control periods; at most 1e+08"]),
    ("duration-1e9", run(None, "--duration", "1e9"), ["simulation.duration: 1e+09", "at most 1e+08"]),
    ("settle-after-end", run({"simulation.settle_time": 20.0}), ["simulation.settle_time: 20: the metrics window must "
                                                                 "open before the run ends"]),
    ("settle-after-end-contact", run({"simulation.settle_time": 10.0, "simulation.settle_from": "contact"}),
     ["simulation.settle_time: 10"]),
    ("duration-0", run(None, "--duration", "0"), ["--duration: 0: expected a finite number > 0"]),
    ("duration-negative", run(None, "--duration", "-1"), ["--duration"]),
    ("duration-nan", run(None, "--duration", "nan"), ["--duration: nan: expected a finite number > 0"]),
    ("duration-text", run(None, "--duration", "x"), ["--duration: 'x': not a number"]),
    ("rbf-1e7-nodes", run({"controller.rbf.nodes": 10 ** 7}), ["controller.rbf.nodes: 10000000: must be <= 10000"]),
    ("rbf-0-nodes", run({"observer.rbf.nodes": 0}), ["observer.rbf.nodes: 0: must be >= 1"]),
    ("rbf-grid-huge", run({"controller.rbf": {"layout": "grid", "per_input": 20, "q_ranges": [[-3, 3], [-3, 3]]}}),
     ["controller.rbf.per_input: 20: a grid of 20^4", "at most 20000"]),
    ("rbf-per-input", run({"controller.rbf": {"layout": "grid", "per_input": 1000}}),
     ["controller.rbf.per_input: 1000: must be <= 100"]),
    ("rbf-seed", run({"controller.rbf": {"layout": "random", "seed": -1}}), ["controller.rbf.seed: -1: must be >= 0"]),
    ("substeps-0", run({"plant.substeps": 0}), ["plant.substeps: 0: must be >= 1"]),
    ("substeps-1e6", run({"plant.substeps": 10 ** 6}), ["plant.substeps: 1000000: must be <= 1000"]),
    ("hgo-eps-tiny", run({"observer": {"type": "hgo", "eps": 1e-300}}), ["observer.eps: 1e-300 s is too small"]),
    ("hidden-1e6", run({"controller": {"type": "nnahpfc", "hidden": 10 ** 6}}),
     ["controller.hidden: 1000000: must be <= 10000"]),
    # run names are folder names inside the output root
    ("name-dotdot", run({"name": "../../x"}, "--out", "ignored"), ["name: '../../x': a run name must be"]),
    ("name-absolute", run({"name": "/tmp/x"}), ["name: '/tmp/x'"]),
    ("name-separator", run({"name": "a/b"}), ["name: 'a/b'"]),
    ("name-dots", run({"name": ".."}), ["name: '..'"]),
    ("name-empty", run({"name": ""}), ["name: ''"]),
    ("name-nul", run({"name": "a\x00b"}), ["name:", "a run name must be"]),
    ("name-long", run({"name": "x" * 300}), ["name:", "1 to 100 letters"]),
    ("run-name-dotdot", compare([{"name": "../x"}]), ["runs.0.name: '../x': a run name must be"]),
    ("run-names-repeated", compare([{"name": "a"}, {"name": "a"}]), ["run names must be unique"]),
    # output paths, checked before anything runs
    ("out-is-a-file", command("run", "{cfg}", *FLAGS, "--out", "{file}"), ["--out:", "exists and is not a folder"]),
    ("out-under-a-file", command("run", "{cfg}", *FLAGS, "--out", "{file}/sub"), ["--out:", "cannot write there"]),
    ("out-in-proc", command("run", "{cfg}", *FLAGS, "--out", "/proc/hpf-pin/x"), ["--out: '/proc/hpf-pin/x': cannot "
                                                                                  "write there"]),
    ("out-nul", command("run", "{cfg}", *FLAGS, "--out", "a\x00b"), ["--out:"]),
    ("default-out-blocked", command("run", "{cfg}", *FLAGS), ["--out (default runs/<name>)"]),
    ("compare-out-is-a-file", command("compare", "{cfg}", "--out", "{file}"), ["--out:", "exists and is not a folder"]),
    ("compare-out-holds-other-files", command("compare", "{cfg}", "--out", "{tmp}"),
     ["--out:", "is not a folder hpf_pin wrote (it has no run.json) and holds c.yaml, file.txt, paper_two_link",
      "--overwrite"]),
    ("html-in-proc", command("view", "{saved}", "--html", "/proc/hpf-pin/page.html"), ["--html:", "cannot write"]),
    ("html-is-a-folder", command("view", "{saved}", "--html", "{tmp}"), ["--html:", "is a folder"]),
    ("init-out-is-a-folder", command("init", str(TWO_LINK), "--out", "{tmp}"), ["--out:", "is a folder"]),
    ("init-out-under-a-file", command("init", str(TWO_LINK), "--out", "{file}/c.yaml"), ["--out:", "not a folder"]),
    ("init-out-exists", command("init", str(TWO_LINK), "--out", "{file}"), ["--out:", "pass --overwrite"]),
    ("config-missing", command("run", "{tmp}/nope.yaml"), ["does not exist"]),
    ("config-is-a-folder", command("run", "{tmp}"), ["is a folder, not a config file"]),
    ("urdf-missing", run({"robot.urdf": "nowhere.urdf"}), ["robot.urdf: file", "nowhere.urdf"]),
    ("urdf-is-a-folder", run({"robot.urdf": "."}), ["robot.urdf: file", "is a folder, not a URDF"]),
    ("robot-name-unknown", run({"robot.urdf": None, "robot.name": "no_such_arm"}), ["robot.name: 'no_such_arm'"]),
    ("urdf-nul", run({"robot.urdf": "a\x00b.urdf"}), ["robot.urdf:", "not a usable path"]),
    ("urdf-not-text", run_urdf("", b"\xff\xfe<robot/>"), ["robot.urdf:", "cannot be read as text"]),
    # URDF inertias, as Pinocchio builds the bodies; urdfdom's own output is caught
    ("urdf-negative-mass", run_urdf(MASS2, '<mass value="-8"/>'), ["robot.urdf: arm.urdf: link 'link2': mass -8: "
                                                                   "must be a finite number >= 0"]),
    ("urdf-zero-mass", run_urdf(MASS2, '<mass value="0"/>'), ["robot.urdf: M(q0) has smallest eigenvalue 0",
                                                              "mostly along joint2"]),
    ("urdf-nan-mass", run_urdf(MASS2, '<mass value="nan"/>'), ["robot.urdf: arm.urdf does not parse: Inertial: mass "
                                                               "[nan] is not a float"]),
    ("urdf-inf-mass", run_urdf(MASS2, '<mass value="inf"/>'), ["link2", "mass [inf]"]),
    ("urdf-inertia-not-psd", run_urdf(MASS2 + "\n      " + INERTIA, MASS2 + '<inertia ixx="-1" ixy="0" ixz="0" '
                                      'iyy="1" iyz="0" izz="1"/>'), ["link 'link2'", "positive semi-definite"]),
    ("urdf-inertia-triangle", run_urdf(MASS2 + "\n      " + INERTIA, MASS2 + '<inertia ixx="1" ixy="0" ixz="0" '
                                       'iyy="1" iyz="0" izz="5"/>'), ["link 'link2'", "triangle inequality"]),
    ("urdf-inertia-nan", run_urdf(MASS2 + "\n      " + INERTIA, MASS2 + '<inertia ixx="nan" ixy="0" ixz="0" '
                                  'iyy="1" iyz="0" izz="1"/>'), ["robot.urdf: arm.urdf"]),
    ("urdf-garbage", run_urdf("", "<robot><link></robot>"), ["robot.urdf: arm.urdf does not parse: not well-formed "
                                                             "XML (mismatched element) at line 1"]),
    ("urdf-empty", run_urdf("", ""), ["robot.urdf: arm.urdf does not parse"]),
    ("urdf-not-xml", run_urdf("", "hello"), ["does not parse"]),
    ("urdf-no-joints", run_urdf("", '<robot name="r"><link name="a"/></robot>'), ["no actuated joint"]),
    # run folders that `view` reads
    ("view-missing", command("view", "{tmp}/nothing", "--html", "{tmp}/p.html"), ["not a saved run"]),
    ("view-truncated-log", view(lambda d: (d / "log.npz").write_bytes((d / "log.npz").read_bytes()[:500])),
     ["log.npz: not a readable log", "truncated or corrupt"]),
    ("view-garbage-log", view(lambda d: (d / "log.npz").write_bytes(b"garbage" * 100)), ["not a readable log"]),
    ("view-pickle-log", view(lambda d: np.save(d / "x.npy", np.array([{}], dtype=object), allow_pickle=True)
                             or os.replace(d / "x.npy", d / "log.npz")), ["not a readable log"]),
    ("view-npy-log", view(lambda d: np.save(d / "x.npy", np.zeros(3)) or os.replace(d / "x.npy", d / "log.npz")),
     ["not an .npz archive"]),
    ("view-text-array", view(lambda d: _log(d, q=np.array(["a"] * 50))), ["array 'q' holds", "not numbers"]),
    ("view-rows-differ", view(lambda d: _rows(d, "q", 5)), ["different numbers of rows"]),
    ("view-wrong-joints", view(lambda d: _log(d, q=np.zeros((50, 3)))), ["q has shape [50, 3]", "one column per "
                                                                          "joint"]),
    ("view-empty-log", view(lambda d: [_rows(d, k, 0) for k in np.load(d / "log.npz").files if k != "K_minus"]),
     ["the log is empty"]),
    ("view-missing-array", view(lambda d: np.savez(d / "log.npz", t=np.zeros(3))), ["array 'q' is missing"]),
    ("view-bad-config", view(lambda d: (d / "config.yaml").write_text("robot: [\n")), ["config.yaml: not valid YAML"]),
    ("view-bad-run-json", view(lambda d: (d / "run.json").write_text("[1, 2]")), ["run.json: format_version"]),
    ("view-newer-run-json", view(lambda d: (d / "run.json").write_text(json.dumps({"format_version": 99}))),
     ["format_version 99 is newer"]),
    ("view-bad-metrics", view(lambda d: (d / "metrics.json").write_text("{")), ["metrics.json: not valid JSON"]),
    ("view-log-is-a-folder", view(lambda d: (d / "log.npz").unlink() or (d / "log.npz").mkdir()),
     ["log.npz' is a folder, not a log"]),
    ("view-v2-changed-metrics", view(lambda d: (d / "metrics.json").write_text("{"), version=2),
     ["saved/metrics.json: 1 B, but run.json lists", "changed or truncated after hpf_pin wrote it"]),
    ("view-v2-same-size", view(lambda d: (d / "config.yaml").write_bytes((d / "config.yaml").read_bytes()
                                                                         .replace(b"K_fp", b"K_fq")), version=2),
     ["saved/config.yaml: its SHA-256 differs from the one run.json lists"]),
    ("view-v2-missing-file", view(lambda d: (d / "metrics.json").unlink(), version=2),
     ["saved/metrics.json: missing, but run.json lists it"]),
    ("view-v2-bad-list", view(lambda d: (d / "run.json").write_text(json.dumps({"format_version": 2, "files": [
        {"name": "../x", "size": 1, "sha256": "0" * 64}]})), version=2), ["run.json: files.0:", "is not {name, size, "
                                                                          "sha256} of a file in the folder"]),
    ("view-fps-0", command("view", "{saved}", "--fps", "0"), ["--fps: 0: expected a finite number > 0"]),
    # arguments
    ("workers-0", command("compare", "{cfg}", "--workers", "0"), ["--workers: 0: expected a number of processes from "
                                                                  "1 to 256"]),
    ("workers-negative", command("compare", "{cfg}", "--workers", "-1"), ["--workers: -1"]),
    ("workers-text", command("compare", "{cfg}", "--workers", "two"), ["--workers: 'two': not a whole number"]),
    ("workers-1000", command("compare", "{cfg}", "--workers", "1000"), ["--workers: 1000"]),
    ("no-command", command(), ["the following arguments are required: command"]),
    ("unknown-command", command("fly"), ["invalid choice: 'fly'"]),
    ("unknown-flag", command("run", "{cfg}", "--bogus"), ["unrecognized arguments: --bogus"]),
    ("zmq-without-viz", command("run", "{cfg}", "--zmq-url", "tcp://x"), ["--zmq-url needs --viz"]),
    ("viz-rate-0", command("run", "{cfg}", "--viz", "--viz-rate", "0"), ["--viz-rate: 0"]),
    ("inspect-ee-on-config", command("inspect", "{cfg}", "--ee", "ee"), ["--ee, --target-force: only for a robot"]),
    ("inspect-not-a-urdf", command("inspect", "{file}"), ["robot.urdf: the URDF", "does not parse"]),
    ("inspect-missing-config", command("inspect", "{tmp}/none.yaml"), ["does not exist"]),
    ("init-unknown-robot", command("init", "no_such_arm"), ["robot.name: 'no_such_arm' is not an example-robot-data"]),
    ("init-target-force-nan", command("init", str(TWO_LINK), "--target-force", "nan"), ["--target-force: nan"]),
    ("init-target-force-negative", command("init", str(TWO_LINK), "--target-force", "-3"), ["--target-force"]),
    ("init-bad-ee", command("init", str(TWO_LINK), "--ee", "tool9"), ['--ee: frame "tool9"']),
]


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A short run folder to view."""
    root = tmp_path_factory.mktemp("saved")
    cfg = write_config(root, {"simulation.duration": 0.05, "simulation.settle_time": 0.0})
    assert main(["run", cfg, *FLAGS, "--out", str(root / "run")]) == 0
    return root / "run"


def _one_line(rc: int, capfd, words, status: int = 2, allow=()) -> str:
    out, err = capfd.readouterr()
    lines = err.strip().splitlines()
    err = "\n" + err
    assert rc == status, err
    assert len(lines) == 1, err
    assert lines[0].startswith("hpf-pin: error: "), err
    for w in words:
        assert w in lines[0], (w, lines[0])
    for leak in LEAKS:
        if leak not in allow:
            assert leak not in out + err, (leak, err)
    return lines[0]


@pytest.mark.parametrize("build, words", [pytest.param(b, w, id=i) for i, b, w in CASES])
def test_bad_input_is_one_line_and_exit_2(build, words, tmp_path, saved, capfd, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a default runs/<name> lands here
    (tmp_path / "runs").write_text("a file where the default output folder would go\n")
    (tmp_path / "paper_two_link").write_text("a file where a comparison's run folder would go\n")
    argv = build(tmp_path, saved)
    capfd.readouterr()
    line = _one_line(main(argv), capfd, words)
    assert "base_dir" not in line or "base_dir: unknown key" in line
    assert not (tmp_path / "o").exists() and not (tmp_path / "ignored").exists()  # nothing ran, nothing written


def test_a_huge_run_fails_fast_with_the_estimate(tmp_path, capfd, monkeypatch):
    from hpf_pin import guards

    monkeypatch.setattr(guards, "available_memory", lambda: 2**30)  # 1 GB free
    argv = run({"simulation.duration": 5e4})(tmp_path, None)  # 5e7 periods x 224 B
    line = _one_line(main(argv), capfd, ["simulation.duration: the log would need about 20.9 GB",
                                         "5e+07 periods x 224 B", "more than 50% of the 1 GB of memory available"])
    assert "shorten the run" in line and not (tmp_path / "o").exists()


def test_what_looks_odd_but_is_fine_runs(tmp_path, capfd):
    """An expression in nominal, a warning once for --duration before the window: status 0."""
    argv = run({"nominal.links.link1.mass": "2*4", "simulation.duration": 0.5})(tmp_path, None)
    assert main(argv + ["--duration", "0.02"]) == 0
    err = capfd.readouterr().err.strip().splitlines()
    warns = [x for x in err if x.startswith("hpf-pin: warning:")]
    assert len(warns) == 1 and "before the metrics window opens" in warns[0]
    assert not any(leak in "\n".join(err) for leak in LEAKS)


def test_an_unexpected_exception_is_one_line_naming_it_and_exit_1(tmp_path, capfd, monkeypatch):
    from hpf_pin import scenario

    def broken(cfg):
        raise ValueError("a bug, not bad input")

    monkeypatch.setattr(scenario, "build_scenario", broken)
    line = _one_line(main(["run", write_config(tmp_path), *FLAGS, "--out", str(tmp_path / "o")]), capfd, [],
                     status=1)
    assert line == "hpf-pin: error: internal error (ValueError: a bug, not bad input); please report it"


def test_help_returns_0(capsys):
    assert main(["--help"]) == 0
    assert "usage: hpf-pin" in capsys.readouterr().out


def test_bad_input_case_count():
    assert len(CASES) >= 150
