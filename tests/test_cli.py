"""CLI smoke tests: files written, one-line errors, divergence keeps the log, signals, warnings once."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from hpf_pin.cli import main
from hpf_pin.metrics import METRIC_UNITS
from hpf_pin.simulation import LOG_KEYS

from .conftest import CONFIGS

REQUIRED_LOG = ["t", "q", "v", "q_hat", "v_hat", "tau", "X", "X_d", "F", "F_d"]


def test_run_writes_metrics_log_and_figure(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", "--out", str(out), "--duration", "0.5", "--no-progress"])
    assert rc == 0
    metrics = json.loads((out / "metrics.json").read_text())
    for key in METRIC_UNITS:
        assert metrics[key] is None  # the window t >= 2 s is empty in a 0.5 s run
        assert np.isfinite(metrics[key + "_full"])
    assert metrics["steps"] == 500 and metrics["wall_time_s"] > 0
    log = np.load(out / "log.npz")
    assert set(REQUIRED_LOG) <= set(log.files) and set(LOG_KEYS) <= set(log.files)
    assert log["t"].shape == (500,) and log["q"].shape == (500, 2) and log["F"].shape == (500, 1)
    assert (out / "figure.png").stat().st_size > 10_000
    assert "rms_force_error" in capsys.readouterr().out


def test_bad_config_is_one_line_and_exit_2(tmp_path, capsys):
    d = yaml.safe_load((CONFIGS / "paper_two_link.yaml").read_text())
    d["controller"]["K_dd"] = 1
    d["robot"]["urdf"] = str(CONFIGS.parent / "robots" / "two_link.urdf")
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(d))
    rc = main(["run", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1 and "controller.K_dd: unknown key" in err[0]
    assert not (tmp_path / "o").exists()


def test_missing_config_file(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.yaml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_divergence_stops_with_message_and_keeps_the_log(tmp_path, capsys):
    d = yaml.safe_load((CONFIGS / "paper_two_link.yaml").read_text())
    d["robot"]["urdf"] = str(CONFIGS.parent / "robots" / "two_link.urdf")
    d["observer"]["K2"] = 4.0e6  # K2 dt^2 = 4: the discrete observer is unstable
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(d))
    out = tmp_path / "o"
    rc = main(["run", str(tmp_path / "c.yaml"), "--out", str(out), "--duration", "3", "--no-progress"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1
    assert "diverged" in err[-1]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["diverged"] and 0 < metrics["steps"] < 3000
    log = np.load(out / "log.npz")
    assert len(log["t"]) == metrics["steps"] and np.all(np.isfinite(log["q"]))


def test_csv_log_matches_the_npz(tmp_path):
    out = tmp_path / "run"
    assert main(["run", "--out", str(out), "--duration", "0.2", "--no-progress", "--no-figure", "--csv"]) == 0
    header = (out / "log.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(out / "log.csv", delimiter=",", skiprows=1)
    log = np.load(out / "log.npz")
    assert table.shape == (200, len(header))
    assert np.allclose(table[:, header.index("F_0")], log["F"][:, 0])
    assert np.allclose(table[:, header.index("q_1")], log["q"][:, 1])
    assert not (out / "figure.png").exists()


def _short_config(tmp_path, **simulation) -> str:
    d = yaml.safe_load((CONFIGS / "paper_two_link.yaml").read_text())
    d["robot"]["urdf"] = str(CONFIGS.parent / "robots" / "two_link.urdf")
    d["simulation"].update(simulation)
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(d))
    return str(tmp_path / "c.yaml")


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)], ids=["SIGTERM", "SIGINT"])
def test_a_signal_keeps_the_partial_log_and_exits_non_zero(tmp_path, sig, status):
    """SIGTERM is handled like Ctrl-C: the log so far is written; the status says which it was."""
    out = tmp_path / "o"
    env = dict(os.environ, PYTHONPATH=str(CONFIGS.parent))
    p = subprocess.Popen([sys.executable, "-m", "hpf_pin.cli", "run", _short_config(tmp_path, duration=600.0),
                          "--no-progress", "--no-figure", "--no-check", "--out", str(out)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # as in a terminal
    try:
        for line in p.stderr:
            if line.startswith("hpf-pin: running"):
                break
        time.sleep(0.5)
        p.send_signal(sig)
        err = p.stderr.read()
        assert p.wait(timeout=60) == status, err
    finally:
        p.kill()
    assert "Traceback" not in err and "interrupted at step" in err
    metrics = json.loads((out / "metrics.json").read_text())
    log = np.load(out / "log.npz")
    assert metrics["interrupted"] and 0 < metrics["steps"] < 600_000 and len(log["t"]) == metrics["steps"]
    assert json.loads((out / "run.json").read_text())["versions"]["pinocchio"]


def test_compare_prints_each_run_warning_once_in_our_words(tmp_path, capfd):
    d = yaml.safe_load(open(_short_config(tmp_path, duration=0.05, settle_time=0.0)))
    d["runs"] = [{"name": "RC", "controller": {"type": "raibert_craig"}}, {"name": "HP"}]  # RC: over the limit
    (tmp_path / "cmp.yaml").write_text(yaml.safe_dump(d))
    assert main(["compare", str(tmp_path / "cmp.yaml"), "--workers", "1", "--out", str(tmp_path / "o")]) == 0
    err = capfd.readouterr().err
    warns = [x for x in err.splitlines() if "warning" in x.lower()]
    assert len(warns) == 1 and warns[0].startswith("hpf-pin: warning: RC: torque limit hit"), err
    assert "RuntimeWarning" not in err and "HpfPinWarning" not in err
