"""Any arm out of the box: `hpf-pin init NAME && hpf-pin run NAME.yaml` on eight arms.

Shorter runs than the README's table (bench/bench_arms.py runs 10 s), the same bounds.
"""

from __future__ import annotations

import contextlib
import io
import json

import pytest
import yaml

from hpf_pin.cli import main

ARMS = ["ur3", "ur5", "ur10", "panda", "xarm7", "z1", "kinova", "so101"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ARMS)
def test_init_then_run_meets_the_bounds(name, tmp_path):
    cfg = tmp_path / f"{name}.yaml"
    with contextlib.redirect_stdout(io.StringIO()) as out:
        assert main(["init", name, "--out", str(cfg)]) == 0
    assert "stable" in out.getvalue() and "UNSTABLE" not in out.getvalue()
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["run", str(cfg), "--out", str(tmp_path / "run"), "--duration", "4", "--no-progress",
                     "--no-figure", "--no-check"]) == 0
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    F_d = yaml.safe_load(cfg.read_text())["task"]["force"][0]["end"]
    assert m["diverged"] is None and m["contact_time"] is not None
    assert m["rms_force_error"] <= 0.05 * F_d
    assert m["rms_position_error"] <= 1e-3
    assert m["max_torque_ratio"] <= 0.8
    with contextlib.redirect_stdout(io.StringIO()) as out:
        assert main(["inspect", "--json", str(cfg)]) == 0
    rep = json.loads(out.getvalue())
    assert rep["stable"] is True and rep["spectral_radius"] < 1.0


def test_init_refuses_to_overwrite(tmp_path, capsys):
    cfg = tmp_path / "ur5.yaml"
    cfg.write_text("keep me\n")
    assert main(["init", "ur5", "--out", str(cfg)]) == 2
    assert cfg.read_text() == "keep me\n"
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hpf-pin: error:") and "--overwrite" in err[0]


def test_inspect_a_bare_robot(capsys):
    assert main(["inspect", "--json", "kinova"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["n"] == 5 and rep["stable"] is True  # j2s6s200_joint_6 does not move the tool point: locked
    assert any(j["type"] == "JointModelRUBZ" for j in rep["joints"])
