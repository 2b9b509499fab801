"""The run folder: what ``hpf-pin run`` and ``hpf-pin compare`` write, and ``hpf-pin view`` reads.

A run folder holds

    run.json      {"format_version": 1, "versions": {"hpf_pin", "pinocchio", "numpy", "python"},
                   "files": [...]}: the folder's format and the versions that wrote it
    metrics.json  :func:`hpf_pin.metrics.compute_metrics` of the run, plus "name" and "interrupted"
    log.npz       the run's named arrays (:data:`hpf_pin.simulation.LOG_KEYS`) and K_minus
    config.yaml   the validated config, its URDF an absolute path (what a replay loads)
    figure.png    the paper's panels (unless the run was written without a figure)
    log.csv       the same arrays, one row per control period (only when asked for)

Each file is written to a temporary file in the same folder and then renamed over the
old one (``os.replace``), so a reader never sees half a file. A figure.png or log.csv
left by an earlier run in the same folder is removed when this run writes none.
A folder written before the format had a version (no run.json) reads as version 0.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Optional, Sequence

import numpy as np

from .errors import ConfigError

__all__ = ["FORMAT_VERSION", "RUN_FILES", "SavedRun", "write_run", "read_run", "versions", "replacing",
           "write_text"]

#: The version of the run folder's format that this hpf_pin writes (and the newest it reads).
FORMAT_VERSION = 1

#: The files of a run folder and what each holds.
RUN_FILES = {
    "run.json": "format version and the versions of hpf_pin, pinocchio, numpy and Python",
    "metrics.json": "the run's metrics",
    "log.npz": "the named arrays of the run, and K_minus",
    "config.yaml": "the validated config (what a replay loads)",
    "figure.png": "the paper's figure panels (optional)",
    "log.csv": "the arrays, one row per control period (optional)",
}


# ------------------------------------------------------------ atomic writes
@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (same suffix) to write to; on success it replaces ``path``."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:12]}.tmp{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    path = Path(path)
    with replacing(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------ writing
def versions() -> dict[str, str]:
    """The versions of hpf_pin, pinocchio, numpy and Python in this process."""
    import pinocchio

    from . import __version__

    return {"hpf_pin": __version__, "pinocchio": pinocchio.__version__, "numpy": np.__version__,
            "python": platform.python_version()}


def _save_npz(path: Path, arrays: dict, K_minus: np.ndarray) -> None:
    with replacing(path) as tmp:
        np.savez_compressed(tmp, K_minus=K_minus, **arrays)


def _save_csv(path: Path, arrays: dict) -> None:
    """One row per period; a vector array becomes columns name_0, name_1, ..."""
    cols, names = [], []
    for k, a in arrays.items():
        a2 = a.reshape(len(a), -1)
        cols.append(a2)
        names += [k] if a.ndim == 1 else [f"{k}_{i}" for i in range(a2.shape[1])]
    with replacing(path) as tmp:
        np.savetxt(tmp, np.hstack(cols), delimiter=",", header=",".join(names), comments="")


def _config_yaml(cfg) -> str:
    """The config as YAML, its URDF as the absolute path of the resolved file."""
    import yaml

    data = cfg.model_dump(mode="json", exclude={"base_dir"})
    data["robot"]["urdf"] = str(cfg.urdf_path().resolve())
    data["robot"]["name"] = None  # the saved config names the resolved file
    return yaml.safe_dump(data, sort_keys=False)


def _save_figure(path: Path, result, cfg) -> None:
    from .plots import plot_runs

    label = f"{cfg.observer.type.upper()} + {cfg.controller.type.upper()}"
    with replacing(path) as tmp:
        plot_runs([(label, result.arrays)], result.K_minus, tmp, cfg.robot.task_axes, title=cfg.name,
                  joint_names=getattr(result, "joint_names", None))


def write_run(out: str | Path, result, cfg, figure: bool = True, csv: bool = False) -> dict:
    """Write the run folder ``out`` of a SimulationResult and its ScenarioConfig; returns the metrics.

    figure.png needs ``figure`` and at least two logged periods; log.csv needs ``csv``.
    """
    from .metrics import compute_metrics

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = ["run.json", "metrics.json", "log.npz", "config.yaml"]
    with_figure = figure and result.steps > 1
    files += ["figure.png"] * with_figure + ["log.csv"] * csv
    info = {"format_version": FORMAT_VERSION, "versions": versions(), "files": files}
    write_text(out / "run.json", json.dumps(info, indent=2) + "\n")
    _save_npz(out / "log.npz", result.arrays, result.K_minus)
    if csv:
        _save_csv(out / "log.csv", result.arrays)
    metrics = compute_metrics(result)
    metrics["name"] = cfg.name
    metrics["interrupted"] = result.interrupted
    write_text(out / "metrics.json", json.dumps(metrics, indent=2) + "\n")
    write_text(out / "config.yaml", _config_yaml(cfg))
    if with_figure:
        _save_figure(out / "figure.png", result, cfg)
    for name in ("figure.png", "log.csv"):
        if name not in files and (out / name).is_file():
            (out / name).unlink()  # an earlier run's, not this one's
    return metrics


# ------------------------------------------------------------------ reading
@dataclass(frozen=True)
class SavedRun:
    """A run folder read back: its config, arrays and metrics."""

    path: Path
    config: object  # ScenarioConfig
    arrays: dict[str, np.ndarray]  # LOG_KEYS arrays, one row per control period
    K_minus: Optional[np.ndarray]  # position-subspace projector (None in a log without it)
    metrics: Optional[dict]  # metrics.json (None when the folder has none)
    format_version: int = 0  # 0: written before run.json existed
    versions: dict = field(default_factory=dict)  # what wrote it (empty for version 0)


def _read_json(path: Path):
    from .guards import read_text

    try:
        return json.loads(read_text(path, "file", "JSON file"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(f"{path}: not valid JSON: {exc}") from None


def _read_info(run_dir: Path) -> tuple[int, dict]:
    """(format_version, versions) from run.json; (0, {}) for a folder without one."""
    path = run_dir / "run.json"
    if not os.path.lexists(path):
        return 0, {}
    info = _read_json(path)
    version = info.get("format_version") if isinstance(info, dict) else None
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise ConfigError(f"{path}: format_version must be a positive integer, got {version!r}")
    if version > FORMAT_VERSION:
        raise ConfigError(f"{path}: format_version {version} is newer than this hpf_pin reads "
                          f"(up to {FORMAT_VERSION}); update hpf_pin to read it")
    found = info.get("versions")
    return version, dict(found) if isinstance(found, dict) else {}


def _read_log(path: Path) -> dict[str, np.ndarray]:
    """The arrays of a log.npz (ConfigError if it is truncated, corrupt or not numbers)."""
    import zipfile
    import zlib

    try:
        loaded = np.load(path, allow_pickle=False)
        if not isinstance(loaded, np.lib.npyio.NpzFile):
            raise ValueError("not an .npz archive of arrays")
        with loaded as npz:
            arrays = {k: np.asarray(npz[k]) for k in npz.files}
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as exc:
        why = " ".join(str(exc).split())[:120] or type(exc).__name__
        raise ConfigError(f"{path}: not a readable log ({why}); the file is truncated or corrupt") from None
    for key, a in arrays.items():
        if a.dtype.kind not in "fiub":
            raise ConfigError(f"{path}: array {key!r} holds {a.dtype} values, not numbers; the log is corrupt")
    return arrays


def read_run(run_dir: str | Path, require: Sequence[str] = ("t",)) -> SavedRun:
    """Read the run folder ``run_dir`` (config.yaml and log.npz; metrics.json if there).

    ``require`` names arrays the log must hold. ConfigError names what is missing or too new.
    """
    from .config import load_config
    from .guards import existing_dir, readable_file

    run_dir = existing_dir(run_dir, "not a saved run:", "run folder")
    cfg_path, log_path = run_dir / "config.yaml", run_dir / "log.npz"
    for p, what in ((cfg_path, "config file"), (log_path, "log")):
        if not os.path.lexists(p):
            raise ConfigError(f"{run_dir} is not a saved run: {p.name} is missing")
        readable_file(p, "file", what)  # not a folder, FIFO, device or symlink loop
    version, found = _read_info(run_dir)
    cfg = load_config(cfg_path)
    arrays = _read_log(log_path)
    K_minus = arrays.pop("K_minus", None)
    for key in require:
        if key not in arrays:
            raise ConfigError(f"{log_path}: array {key!r} is missing")
    rows = {len(a) for k, a in arrays.items() if a.ndim >= 1}
    if len(rows) > 1 or any(a.ndim == 0 for a in arrays.values()):
        raise ConfigError(f"{log_path}: the arrays have different numbers of rows {sorted(rows)}; the log is corrupt")
    metrics_path = run_dir / "metrics.json"
    metrics = _read_json(metrics_path) if os.path.lexists(metrics_path) else None
    return SavedRun(run_dir, cfg, arrays, K_minus, metrics, version, found)
