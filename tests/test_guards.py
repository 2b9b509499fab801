"""The checks made before anything runs (hpf_pin.guards) and the safe evaluator's bounds."""

from __future__ import annotations

import os
from types import SimpleNamespace

import numpy as np
import pytest

from hpf_pin.errors import ConfigError, ModelError
from hpf_pin.guards import (
    MAX_RBF_SIZE,
    captured_stderr,
    check_run_size,
    check_window,
    log_bytes,
    parser_errors,
    writable_dir,
    writable_file,
)
from hpf_pin.rbf import build_rbf
from hpf_pin.schema import number, safe_eval

from .conftest import TWO_LINK


def test_captured_stderr_takes_what_c_code_writes_to_fd_2(capfd):
    with captured_stderr() as lines:
        os.write(2, b"Error:   Inertial: mass [nan] is not a float\n         at line 380 in link.cpp\n")
    assert capfd.readouterr().err == ""
    assert parser_errors(lines) == ["Inertial: mass [nan] is not a float"]
    os.write(2, b"after\n")
    assert capfd.readouterr().err == "after\n"  # the descriptor is back


def test_urdfdom_output_becomes_our_one_error(capfd):
    from hpf_pin.robot import parse_urdf

    with pytest.raises(ModelError, match=r"arm does not parse: not well-formed XML \(parsing text\) at line 1"):
        parse_urdf("hello", "arm")
    assert capfd.readouterr().err == ""


def test_run_size_refuses_above_the_bounds_with_the_estimate():
    assert log_bytes(1000, 2, 2, 1) == 1000 * (2 + 18 + 6 + 2) * 8
    assert check_run_size([(1000, 2, 2, 1)], available=2**30) == 224_000
    with pytest.raises(ConfigError, match=r"1e\+09 control periods: at most 1e\+08"):
        check_run_size([(10**9, 2, 2, 1)], available=2**50)
    with pytest.raises(ConfigError, match=r"about 8.34 GB \(1e\+07 periods x 224 B, 1e\+07 periods x 224 B"):
        check_run_size([(10**7, 2, 2, 1)] * 2, available=2**33)  # two logs held together: 8 GB is too little


def test_simulation_refuses_a_run_that_does_not_fit_before_allocating(paper_cfg):
    from hpf_pin.scenario import build_scenario

    sim = build_scenario(paper_cfg)
    with pytest.raises(ConfigError, match="duration: 1e\\+12 control periods"):
        sim.run(duration=1e9)


def test_metrics_window_inside_the_run():
    sim = SimpleNamespace(duration=1.0, dt=0.001, settle_time=0.999)
    assert check_window(sim) is None
    with pytest.raises(ConfigError, match="simulation.settle_time: 1: the metrics window must open"):
        check_window(SimpleNamespace(duration=1.0, dt=0.001, settle_time=1.0))
    assert "--duration 1 s" in check_window(SimpleNamespace(duration=1.0, dt=0.001, settle_time=2.0), True)


def test_output_paths(tmp_path):
    assert writable_dir(tmp_path / "a" / "b", "--out").is_dir()
    assert not [p for p in (tmp_path / "a" / "b").iterdir()]  # the probe is gone
    (tmp_path / "f").write_text("x")
    for bad, words in [(tmp_path / "f", "exists and is not a folder"), (tmp_path / "f" / "g", "cannot write there"),
                       ("/proc/hpf-pin", "cannot write there")]:
        with pytest.raises(ConfigError, match=words):
            writable_dir(bad, "--out")
    with pytest.raises(ConfigError, match="--html: .*: is a folder"):
        writable_file(tmp_path, "--html")


def test_safe_eval_bounds_exponents_and_stays_real():
    assert safe_eval("2**10") == 1024.0 and safe_eval("-2*pi/3") == pytest.approx(-2.0943951023931953)
    for text, words in [("2**10000", "exponent"), ("9**9**9", "exponent"), ("1/0", "divides by zero"),
                        ("10.0**300*10.0**300", "finite"), ("(-8)**(1/3)", "not a real number"),
                        ("sqrt(-1)", "not a real number"), ("1" * 300, "at most 200 characters"),
                        ("[1]", "not a number"), ("True", "not a number")]:
        with pytest.raises(ValueError, match=words):
            safe_eval(text)
    for value, words in [(True, "true/false"), (float("nan"), "finite"), (10**400, "too large"), ([1], "a number")]:
        with pytest.raises(ValueError, match=words):
            number(value)


def test_rbf_work_per_period_is_bounded():
    cfg = SimpleNamespace(layout="diagonal", nodes=10_000, range=(-1.0, 1.0), width=0.5)
    n = MAX_RBF_SIZE // (2 * 10_000) + 1  # inputs enough to pass the bound
    with pytest.raises(ConfigError, match=r"controller.rbf.nodes: 10000: 10000 nodes x \d+ inputs is more than"):
        build_rbf(cfg, np.full(n, -1.0), np.full(n, 1.0), "controller.rbf")


def test_inertias_are_checked_as_pinocchio_builds_the_bodies():
    from hpf_pin.robot import RobotModel

    xml = TWO_LINK.read_text()
    RobotModel.from_urdf_string(xml, "ee")  # point masses, zero rotational inertia: physical
    tool = xml.replace('<link name="ee"/>', '<link name="ee"><inertial><mass value="0"/><inertia ixx="0" ixy="0" '
                       'ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>')
    RobotModel.from_urdf_string(tool, "ee")  # a massless tool frame, merged into link2: fine
    heavy_tool = tool.replace('<mass value="0"/>', '<mass value="-1"/>')
    with pytest.raises(ModelError, match="link 'ee': mass -1"):
        RobotModel.from_urdf_string(heavy_tool, "ee")  # negative even where link2's mass hides it after merging
