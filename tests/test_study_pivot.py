"""A study's metric pivoted by run and grid fields (hpf_pin/study/pivot.py): cells, statuses, claims, the command."""

from __future__ import annotations

import pytest

from hpf_pin.errors import ConfigError
from hpf_pin.study import pivot as pv
from hpf_pin.study.table import ResultsTable

FIELDS = ["sensors.profile", "sensors.actuator.delay"]
DIV = "the arm's velocity exceeded 1000 rad/s (or became non-finite) at t = 0.761 s"
EPS = "observer.eps: 0.002 s is too small for dt = 0.002 s"


def _row(run, profile, delay, point, status="ok", v=None, f=None, x=None, sample=None, error="", diverged=""):
    return {"run": run, "point": point, "sample": sample, "sensors.profile": profile, "sensors.actuator.delay": delay,
            "status": status, "rms_velocity_estimation_error": v, "rms_force_error": f, "rms_position_error": x,
            "diverged": diverged, "error": error, "run_id": f"{run}-{point}-{sample}"}


ROWS = [  # written in an order other than the grid's, as a sweep's workers finish
    _row("NNO", "servo", 1, 3, "diverged", diverged=DIV),
    _row("HGO", "servo", 1, 3, "failed", error=EPS),
    _row("NNO", "ideal", 0, 0, v=0.01, f=0.5, x=1e-3),
    _row("HGO", "ideal", 0, 0, v=0.02, f=0.4, x=2e-3),
    _row("NNO", "ideal", 1, 1, v=0.05, f=0.9, x=3e-3),
    _row("HGO", "ideal", 1, 1, v=0.03, f=0.8, x=4e-3),
    _row("NNO", "servo", 0, 2, v=0.2, f=2.0, x=5e-3, sample=0),
    _row("NNO", "servo", 0, 2, v=0.4, f=4.0, x=7e-3, sample=1),
    _row("NNO", "servo", 0, 2, "diverged", diverged=DIV, sample=2),
    _row("HGO", "servo", 0, 2, "failed", error=EPS, sample=0),
    _row("HGO", "servo", 0, 2, "failed", error="another reason", sample=1),
]


@pytest.fixture
def study(tmp_path):
    with ResultsTable(tmp_path, FIELDS) as table:  # the sweep's own writer
        for r in ROWS:
            table.append(r)
    return tmp_path


def test_cells_by_grid_fields_and_run_in_grid_order(study):
    fields, rows = pv.read_study(study)
    assert fields == FIELDS
    p = pv.pivot(rows, "rms_position_error", FIELDS)
    assert p.keys == [("ideal", 0), ("ideal", 1), ("servo", 0), ("servo", 1)]  # by grid point, not by finish
    assert p.runs == ["HGO", "NNO"]  # by name
    assert p.cells[(("ideal", 1), "HGO")].value == pytest.approx(4.0)  # [mm]
    assert p.cells[(("ideal", 1), "HGO")].text() == "4"
    mixed = p.cells[(("servo", 0), "NNO")]  # two draws ran, one diverged: the mean of those that ran
    assert mixed.status == "mixed" and mixed.value == pytest.approx(6.0)
    assert mixed.text() == "6 (2 of 3 ran; 1 diverged)"


def test_diverged_and_failed_cells_say_so_with_the_time_and_the_reason(study):
    _, rows = pv.read_study(study)
    p = pv.pivot(rows, "rms_force_error", FIELDS)
    assert p.cells[(("servo", 1), "NNO")].text() == "diverged at t = 0.761 s"
    failed = p.cells[(("servo", 1), "HGO")]
    assert failed.status == "failed" and failed.text() == "failed [1]"
    both = p.cells[(("servo", 0), "HGO")]  # two draws, two reasons
    assert both.text() == "failed [1, 2]" and p.notes == [EPS, "another reason"]  # each reason once
    table = pv.markdown(p)
    assert "| servo | 1 | failed [1] | diverged at t = 0.761 s |" in table
    assert "| ideal | 0 | 0.4 | 0.5 |" in table


def test_claim_verdicts_yes_no_and_undecided(study):
    _, rows = pv.read_study(study)
    p = pv.pivot(rows, "rms_velocity_estimation_error", FIELDS)
    verdicts = pv.claim(p, "NNO", "HGO")
    assert [c.holds for c in verdicts] == [True, False, None, None]
    assert verdicts[0].text == "yes: 0.01 < 0.02" and verdicts[1].text == "no: 0.05 >= 0.03"
    assert verdicts[2].text == "undecided: NNO mixed, HGO failed"
    assert verdicts[3].text == "undecided: NNO diverged, HGO failed"
    assert [c.holds for c in pv.claim(p, "HGO", "NNO")] == [False, True, None, None]
    text = pv.claim_markdown(p, {"NNO < HGO": verdicts})
    assert "- sensors.profile = ideal: NNO < HGO holds at 1 of 2" in text
    assert "- sensors.profile = servo: NNO < HGO holds at 0 of 2 (2 undecided)" in text
    with pytest.raises(ConfigError, match=r"--claim: 'PPO': no such run in the table; runs: HGO, NNO"):
        pv.claim(p, "PPO", "HGO")


def test_report_numbers_notes_once_across_metrics_and_keeps_the_run_order(study):
    text, pivots = pv.report(study, runs=["HGO", "NNO"], claims=["NNO<HGO"])
    assert [p.runs for p in pivots] == [["HGO", "NNO"]] * 3
    assert text.count(f"] {EPS}") == 1 and text.count("] another reason") == 1
    assert "**RMS position error [mm]**" in text and "| sensors.profile | sensors.actuator.delay | HGO | NNO |" in text
    assert "**RMS velocity estimation error: NNO < HGO**" in text
    by_delay, _ = pv.report(study, by=["sensors.actuator.delay"], metrics=["rms_force_error"])
    assert "| 0 | 0.4 (1 of 3 ran; 2 failed) | 2.17 (3 of 4 ran; 1 diverged) |" in by_delay  # ideal, servo merged


def test_the_command_writes_the_tables_and_the_figure(study, tmp_path, capsys):
    md, png = tmp_path / "t.md", tmp_path / "f.png"
    assert pv.main([str(study), "--claim", "NNO<HGO", "--markdown", str(md), "--figure", str(png)]) == 0
    assert "| ideal | 1 | 0.03 | 0.05 |" in md.read_text()
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert pv.main([str(study)]) == 0 and (study / "pivot.md").is_file() and (study / "pivot.png").is_file()


@pytest.mark.parametrize("args, words", [
    (["--runs", "NNO,PPO"], "--runs: 'PPO': no such run in the table; runs: HGO, NNO"),
    (["--by", "controller.K_fp"], "--by: 'controller.K_fp': no such field in the table"),
    (["--metrics", "rms_forse_error"], "--metrics: 'rms_forse_error': no such column"),
    (["--claim", "NNO"], "--claim: 'NNO': expected RUN_A<RUN_B"),
    (["--markdown", "/nonexistent/dir/t.md"], "its folder /nonexistent/dir does not exist"),
])
def test_bad_input_is_one_error_line_and_exit_2(study, capsys, args, words):
    assert pv.main([str(study), *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hpf-pin: error: ") and words in err and err.count("\n") == 1
    assert not (study / "pivot.md").exists()


def test_a_folder_without_a_study_is_refused(tmp_path, capsys):
    assert pv.main([str(tmp_path)]) == 2
    assert "no results.csv in it" in capsys.readouterr().err


def test_heat_maps_sit_side_by_side_unless_too_wide(study, tmp_path, monkeypatch):
    from PIL import Image

    _, pivots = pv.report(study)
    wide = pv.figure(pivots, tmp_path / "wide.png")
    monkeypatch.setattr(pv, "MAX_WIDTH", 5.0)
    tall = pv.figure(pivots, tmp_path / "tall.png", title="a title")
    (w1, h1), (w2, h2) = Image.open(wide).size, Image.open(tall).size
    assert w1 > 3 * h1 and h2 > 1.5 * w2  # three maps in a row, or in a column
