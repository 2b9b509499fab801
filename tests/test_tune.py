"""hpf-pin tune and compare --tune, on the real Dask engine (2 workers), short runs."""

from __future__ import annotations

import csv
import warnings

import numpy as np
import pytest

from hpf_pin.cli import main
from hpf_pin.config import load_config
from hpf_pin.errors import HpfPinWarning
from hpf_pin.methods import CONTROLLERS, OBSERVERS
from hpf_pin.metrics import compute_metrics
from hpf_pin.scenario import build_scenario
from hpf_pin.study.worker import POSITION_SCALE

from .conftest import CONFIGS

pytestmark = pytest.mark.slow  # on the Dask engine; the study code's unit tests are in test_study_units.py

PAPER = CONFIGS / "paper_two_link.yaml"
DURATION = 3.0  # [s] per trial


def J_of(path, duration=None) -> float:
    """J of a config file, run here: rms_force_error_full / max|F_d| + rms_position_error_full / 1 mm."""
    cfg = load_config(path, {"simulation.duration": duration} if duration is not None else None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HpfPinWarning)
        result = build_scenario(cfg).run()
    m = compute_metrics(result)
    A_F = float(np.max(np.linalg.norm(result.arrays["F_d"], axis=1)))
    return m["rms_force_error_full"] / A_F + m["rms_position_error_full"] / POSITION_SCALE


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """The out folder of `tune` on the paper preset, 8 trials of 3 s, per seed 0, 1, 2."""
    outs = {}
    for seed in (0, 1, 2):
        out = tmp_path_factory.mktemp(f"tune{seed}")
        rc = main(["tune", str(PAPER), "--trials", "8", "--seed", str(seed), "--duration", str(DURATION),
                   "--workers", "2", "--out", str(out), "--no-progress"])
        assert rc == 0
        outs[seed] = out
    return outs


def test_every_method_declares_its_main_gains():
    for kind, cls in {**OBSERVERS, **CONTROLLERS}.items():
        assert all(g in cls.model_fields for g in cls.main_gains), kind
    assert OBSERVERS["oracle"].main_gains == ()
    assert CONTROLLERS["hpftc"].main_gains == ("K_pp", "K_fp", "K_d")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_tuned_config_beats_the_preset(tuned, seed):
    out = tuned[seed]
    J_start = J_of(PAPER, DURATION)
    J_tuned = J_of(out / "tuned.yaml", DURATION)  # over the trials' 3 s
    assert J_tuned < J_start
    assert load_config(out / "tuned.yaml").simulation.duration == 10.0  # the preset's own: --duration was the trials'

    with open(out / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 8 and {r["number"] for r in rows} == {str(k) for k in range(8)}
    start = next(r for r in rows if r["number"] == "0")
    assert float(start["controller.K_pp"]) == 25.0 and float(start["J"]) == pytest.approx(J_start, rel=1e-9)
    best = min(float(r["J"]) for r in rows if r["status"] == "ok")
    assert J_tuned == pytest.approx(best, rel=1e-9)
    head = (out / "tuned.yaml").read_text().splitlines()[:3]
    assert any("J before" in line for line in head)
    assert (out / "figure.png").stat().st_size > 10_000  # J per trial and against each gain
    report = (out / "report.md").read_text()
    assert "best J" in report and "failed or diverged trials" in report and "hpf-pin tune" in report


def test_tuned_yaml_runs_with_hpf_pin_run(tuned, tmp_path):
    rc = main(["run", str(tuned[0] / "tuned.yaml"), "--out", str(tmp_path / "run"), "--no-progress"])
    assert rc == 0
    assert (tmp_path / "run" / "metrics.json").is_file()


@pytest.mark.parametrize("param", ["controller.K_xx=loguniform(1,2)", "controller.K_pp=normal(25,5)",
                                   "controller.K_pp=beta(1,2)", "controller.K_pp", "controller.K_pp=uniform(5,1)",
                                   "controller.K_pp=loguniform(0,10)", "controller.K_pp=choice([1,2],3)",
                                   "controller.K_pp=uniform(-50,-10)"])
def test_bad_param_is_one_line_and_exit_2(param, tmp_path, capsys):
    rc = main(["tune", str(PAPER), "--param", param, "--trials", "2", "--workers", "2", "--out",
               str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and err[0].startswith("hpf-pin: error: "), err
    assert not (tmp_path / "o" / "trials.csv").exists()


def test_a_comparison_is_tuned_with_compare(tmp_path, capsys):
    rc = main(["tune", str(CONFIGS / "paper_case1.yaml"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "compare" in err[0] and "--tune" in err[0]


def test_compare_tune_writes_both_tables(tmp_path, capsys):
    out = tmp_path / "case1"
    rc = main(["compare", str(CONFIGS / "paper_case1.yaml"), "--tune", "4", "--duration", str(DURATION),
               "--workers", "2", "--out", str(out)])
    assert rc == 0
    assert (out / "comparison.md").is_file() and (out / "tuned" / "comparison.md").is_file()
    for run in ("HGO+IHPFC", "HGO+NNBRHFPC", "NNO+HPFTC"):
        assert (out / "tune" / run / "tuned.yaml").is_file()
        assert len((out / "tune" / run / "trials.csv").read_text().splitlines()) == 5
    text = (out / "tuning.md").read_text()
    assert "| claim | as configured | as tuned | verdict changes |" in text
    assert text.count("verdict changes") == 1 and "### As tuned" in text


def test_the_position_scale_of_J(tmp_path, capsys):
    """--position-scale 24 gives J = rms_force_error_full / max|F_d| + rms_position_error_full / 24 mm, in every
    trial's row; compare takes it only with --tune."""
    out = tmp_path / "t"
    assert main(["tune", str(PAPER), "--trials", "2", "--duration", "1", "--position-scale", "24", "--workers", "2",
                 "--no-progress", "--out", str(out)]) == 0
    with open(out / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:  # the paper's triangle F_d (20 N <-> 24 N, period 2 s) reaches 24 N at t = 1 s
        J = float(r["rms_force_error_full"]) / 24.0 + float(r["rms_position_error_full"]) / 0.024
        assert float(r["J"]) == pytest.approx(J, rel=1e-3)
    assert "/ 24 mm" in (out / "report.md").read_text()
    capsys.readouterr()
    assert main(["compare", str(CONFIGS / "paper_case1.yaml"), "--position-scale", "24"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--position-scale: 24: only with --tune" in err[0]
