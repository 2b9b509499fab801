"""The sensor studies (configs/study_sensors_*.yaml) and what they need of a sweep: every profile at its own
period, the actuator delay over the profile's, and grid points where a run does not build as failed rows."""

from __future__ import annotations

import contextlib
import io
import warnings

import pytest
import yaml

from hpf_pin.cli import main
from hpf_pin.config import parse_config, read_config_data
from hpf_pin.errors import ConfigError, HpfPinWarning
from hpf_pin.sensor_profiles import read_profile
from hpf_pin.study import pivot as pv
from hpf_pin.study.spec import load_study
from hpf_pin.study.worker import run_task

from .conftest import CONFIGS

PROFILES = ["ideal", "franka", "ati_ft", "ur_eseries", "hobby_servo"]
OBSERVERS = ["ORACLE", "FD", "HGO", "NNO"]
STUDIES = {"study_sensors_two_link": [f"{o}.{g}" for g in ("auto", "paper") for o in OBSERVERS],
           "study_sensors_ur5": [f"{o}.auto" for o in OBSERVERS]}
EPS_REFUSED = "observer.eps: 0.002 s is too small for dt = 0.002 s"


@pytest.mark.parametrize("name", STUDIES)
def test_a_study_validates_and_crosses_its_runs_with_profiles_and_delays(name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HpfPinWarning)  # the two-link's failed rows: the next test
        study = load_study(CONFIGS / f"{name}.yaml")  # every grid point of every run built (invalid: row aside)
    runs = STUDIES[name]
    assert [r for r, _ in study.runs] == runs
    assert study.grid == {"sensors.profile": PROFILES, "sensors.actuator.delay": [0, 1, 2]}
    tasks = study.tasks()
    assert study.size == len(tasks) == len(runs) * 15 and len({t.run_id for t in tasks}) == len(tasks)
    for t in tasks[::7]:
        cfg = parse_config(t.data, t.base_dir)
        prof = read_profile(t.values["sensors.profile"])
        assert cfg.simulation.dt == prof.simulation_dt  # dt: profile
        assert cfg.sensors.actuator.delay == t.values["sensors.actuator.delay"]  # over the profile's own
        assert cfg.sensors.force.lowpass == prof.sensors.get("force", {}).get("lowpass")  # the rest kept
    auto = [parse_config(t.data, t.base_dir) for t in tasks[:len(runs)] if t.run.endswith(".auto")]
    assert all(c.controller.K_d == "auto" and c.controller.K_fp == "auto" for c in auto)
    assert [c.observer.cutoff for c in auto if c.observer.type == "fd"] == ["auto"]


def test_the_papers_hgo_at_two_milliseconds_is_a_failed_row_with_the_reason():
    with pytest.warns(HpfPinWarning, match=r"6 runs of 120 do not build .* \(run 'HGO\.paper', "
                                           r"sensors\.profile=ur_eseries, sensors\.actuator\.delay=0\)"):
        study = load_study(CONFIGS / "study_sensors_two_link.yaml")
    hgo = [t for t in study.tasks() if t.run == "HGO.paper"]
    slow = [t for t in hgo if read_profile(t.values["sensors.profile"]).simulation_dt == 0.002]
    assert len(slow) == 6 and all(t.error is None for t in hgo)  # parsed: the refusal comes when it is built
    row = run_task(slow[0])
    assert row["status"] == "failed" and EPS_REFUSED in row["error"]


def _study(tmp_path, invalid=None, eps=0.002, dts=(0.001, 0.002)) -> object:
    """paper_two_link with the paper's HGO over a grid of periods; ``invalid`` the sweep's key."""
    _, data = read_config_data(CONFIGS / "paper_two_link.yaml")
    data["robot"]["urdf"] = str((CONFIGS / data["robot"]["urdf"]).resolve())
    data["observer"] = {"type": "hgo", "alpha1": 3.0, "alpha2": 2.0, "eps": eps}
    data["sweep"] = {"set": {"simulation.dt": list(dts)}}
    if invalid is not None:
        data["sweep"]["invalid"] = invalid
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(data))
    return load_study(tmp_path / "s.yaml", duration=0.2)


def test_by_default_a_grid_point_that_does_not_build_stops_the_study(tmp_path):
    with pytest.raises(ConfigError, match=r"simulation\.dt=0\.002\).*observer\.eps: 0\.002 s is too small"):
        _study(tmp_path)
    with pytest.raises(ConfigError, match=r"simulation\.dt=0\.002\)"):
        _study(tmp_path, invalid="stop")


def test_invalid_row_runs_the_other_points_and_makes_a_failed_row(tmp_path):
    with pytest.warns(HpfPinWarning, match=r"sweep\.invalid: row: 1 run of 2 does not build .* the first: .*"
                                           r"simulation\.dt=0\.002\): observer\.eps: 0\.002 s is too small"):
        study = _study(tmp_path, invalid="row")
    ok, bad = study.tasks()
    assert run_task(ok)["status"] == "ok"
    row = run_task(bad)
    assert row["status"] == "failed" and EPS_REFUSED in row["error"] and row["simulation.dt"] == 0.002


def test_invalid_row_still_refuses_a_run_that_builds_nowhere(tmp_path):
    with pytest.raises(ConfigError, match="builds at no grid point"):
        _study(tmp_path, invalid="row", eps=0.001, dts=(0.002, 0.003))


def test_a_bad_invalid_value_is_named(tmp_path):
    with pytest.raises(ConfigError, match=r"sweep\.invalid: 'skip': expected stop .* or row"):
        _study(tmp_path, invalid="skip")


@pytest.mark.slow
def test_the_two_link_study_runs_through_the_sweep_and_the_pivot(tmp_path):
    """The whole grid through `hpf-pin sweep --workers 2` (short runs), then its tables and claim."""
    out = tmp_path / "study"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["sweep", str(CONFIGS / "study_sensors_two_link.yaml"), "--duration", "2.2", "--workers", "2",
                   "--out", str(out), "--no-progress"])
    assert rc == 0 and "120 runs in" in buf.getvalue(), buf.getvalue()
    assert pv.main([str(out), "--claim", "NNO.paper<HGO.paper", "--markdown", str(tmp_path / "t.md"),
                    "--figure", str(tmp_path / "f.png")]) == 0
    text, pivots = pv.report(out, claims=["NNO.paper<HGO.paper"])
    p = pivots[0]
    assert len(p.keys) == 15 and p.runs == sorted(STUDIES["study_sensors_two_link"])
    for profile in ("ur_eseries", "hobby_servo"):
        assert all(p.cells[((profile, d), "HGO.paper")].status == "failed" for d in (0, 1, 2))
    assert p.cells[(("ideal", 0), "ORACLE.paper")].status == "ok"
    assert EPS_REFUSED in text and "undecided: HGO.paper failed" in text
