"""The run folder: written as a whole with its manifest, read back for a replay."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pinocchio
import pytest

import hpf_pin
from hpf_pin.config import load_config, preset_path
from hpf_pin.errors import ConfigError
from hpf_pin.runfolder import FORMAT_VERSION, read_run, replacing, write_run, write_text
from hpf_pin.scenario import build_scenario
from hpf_pin.simulation import LOG_KEYS


@pytest.fixture(scope="module")
def short_run():
    cfg = load_config(preset_path("paper"), {"simulation.duration": 0.05})
    return cfg, build_scenario(cfg).run()


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def test_write_then_read_gives_the_run_back(short_run, tmp_path):
    cfg, result = short_run
    out = tmp_path / "run"
    metrics = write_run(out, result, cfg, figure=True, csv=True)
    assert {p.name for p in out.iterdir()} == {"run.json", "metrics.json", "log.npz", "config.yaml", "figure.png",
                                               "log.csv"}
    info = json.loads((out / "run.json").read_text())
    assert info["format_version"] == FORMAT_VERSION
    assert info["versions"]["hpf_pin"] == hpf_pin.__version__
    assert info["versions"]["pinocchio"] == pinocchio.__version__ and info["versions"]["numpy"] == np.__version__
    assert info["kind"] == "run" and len(info["write_id"]) == 36
    listed = {e["name"]: e for e in info["files"]}
    assert sorted(listed) == sorted(p.name for p in out.iterdir() if p.name != "run.json")
    for name, e in listed.items():
        data = (out / name).read_bytes()
        assert e["size"] == len(data) and e["sha256"] == hashlib.sha256(data).hexdigest(), name
    saved = read_run(out)
    assert saved.format_version == FORMAT_VERSION and saved.versions == info["versions"]
    assert set(saved.arrays) == set(LOG_KEYS)
    for key, a in result.arrays.items():
        assert np.array_equal(saved.arrays[key], a, equal_nan=True), key
    assert np.array_equal(saved.K_minus, result.K_minus)
    assert saved.metrics == json.loads(json.dumps(metrics)) and saved.metrics["name"] == cfg.name
    assert saved.config.urdf_path() == cfg.urdf_path()
    same = ("observer", "controller", "task", "simulation", "environment", "nominal")
    assert {k: saved.config.model_dump()[k] for k in same} == {k: cfg.model_dump()[k] for k in same}
    assert _leftovers(out) == []


def test_rewriting_a_folder_drops_the_earlier_runs_optional_files(short_run, tmp_path):
    cfg, result = short_run
    out = tmp_path / "run"
    write_run(out, result, cfg, figure=True, csv=True)
    write_run(out, result, cfg, figure=False)
    assert not (out / "figure.png").exists() and not (out / "log.csv").exists()
    assert [e["name"] for e in json.loads((out / "run.json").read_text())["files"]] == ["config.yaml", "log.npz",
                                                                                       "metrics.json"]
    assert _leftovers(out) == [] and _leftovers(tmp_path) == []


def test_a_folder_without_run_json_still_reads(short_run, tmp_path):
    cfg, result = short_run
    out = tmp_path / "old"
    write_run(out, result, cfg, figure=False)
    (out / "run.json").unlink()
    saved = read_run(out, require=("t", "q", "F_e", "X_d", "X"))
    assert saved.format_version == 0 and saved.versions == {}
    assert len(saved.arrays["t"]) == 50


def test_a_newer_or_bad_format_version_is_named(short_run, tmp_path):
    cfg, result = short_run
    out = tmp_path / "run"
    write_run(out, result, cfg, figure=False)
    (out / "run.json").write_text(json.dumps({"format_version": FORMAT_VERSION + 1}))
    with pytest.raises(ConfigError, match=rf"run\.json: format_version {FORMAT_VERSION + 1} is newer"):
        read_run(out)
    (out / "run.json").write_text(json.dumps({"format_version": "one"}))
    with pytest.raises(ConfigError, match=r"format_version must be a positive integer"):
        read_run(out)
    (out / "run.json").write_text("{")
    with pytest.raises(ConfigError, match=r"run\.json: not valid JSON"):
        read_run(out)


def test_missing_files_and_arrays_are_named(short_run, tmp_path):
    cfg, result = short_run
    with pytest.raises(ConfigError, match="not a saved run: config.yaml is missing"):
        read_run(tmp_path)
    out = tmp_path / "run"
    write_run(out, result, cfg, figure=False)
    with pytest.raises(ConfigError, match=r"array 'theta' is missing"):
        read_run(out, require=("t", "theta"))


def test_a_failed_write_keeps_the_old_file_and_leaves_no_temporary(tmp_path):
    path = write_text(tmp_path / "metrics.json", "old\n")
    with pytest.raises(RuntimeError):
        with replacing(path) as tmp:
            assert tmp.parent == path.parent and tmp.suffix == ".json"
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert path.read_text() == "old\n"
    assert _leftovers(tmp_path) == []


def test_the_library_never_imports_the_cli():
    package = Path(hpf_pin.__file__).parent
    for path in package.rglob("*.py"):
        if path.name == "cli.py" and path.parent == package:
            continue
        text = path.read_text()
        assert "from .cli" not in text and "hpf_pin.cli" not in text and "from ..cli" not in text, path
