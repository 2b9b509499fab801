"""Fast unit tests of the study code (table, spec, sweep, tune, engine) without a Dask cluster."""

from __future__ import annotations

import shutil
from concurrent.futures import Future

import pytest

from hpf_pin.study.spec import load_study
from hpf_pin.study.table import ResultsTable, read_rows

from .conftest import CONFIGS, ROOT

PAPER = CONFIGS / "paper_two_link.yaml"


def _row(i: int, **kw) -> dict:
    return {"run": "a", "point": i, "f": i, "status": "ok", "run_id": f"r{i}", **kw}


# ------------------------------------------------------------------ results.csv
def test_a_whole_row_with_a_newline_in_a_field_is_kept(tmp_path):
    with ResultsTable(tmp_path, ["f"]) as t:
        t.append(_row(0, status="failed", error="line 1\nline 2"))
        t.append(_row(1))
    _, rows = read_rows(tmp_path / "results.csv")
    assert [(r["run_id"], r["error"]) for r in rows] == [("r0", "line 1\nline 2"), ("r1", "")]


def test_a_row_torn_inside_a_quoted_newline_is_cut_and_resume_appends_cleanly(tmp_path):
    with ResultsTable(tmp_path, ["f"]) as t:
        t.append(_row(0))
    path = tmp_path / "results.csv"
    whole = path.read_bytes()
    (tmp_path / "x").mkdir()
    with ResultsTable(tmp_path / "x", ["f"]) as t2:
        t2.append(_row(1, status="failed", error="first line\nsecond line"))
    torn_row = (tmp_path / "x" / "results.csv").read_bytes().split(b"\n", 1)[1]  # the row, after the header
    cut = torn_row.index(b"second")  # the process died after the newline inside the quoted field
    path.write_bytes(whole + torn_row[:cut])
    _, rows = read_rows(path)
    assert [r["run_id"] for r in rows] == ["r0"]
    with ResultsTable(tmp_path, ["f"], resume=True) as t:
        assert t.done == {"r0"}
        t.append(_row(2))
    _, rows = read_rows(path)
    assert [r["run_id"] for r in rows] == ["r0", "r2"]  # the torn fragment does not swallow the next row


# ------------------------------------------------------------------ results.parquet
def test_parquet_types_of_empty_and_mixed_columns(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    pa = pytest.importorskip("pyarrow")
    with ResultsTable(tmp_path, ["controller.robust.type"]) as t:
        for i, v in enumerate([1, "sat", 2.5]):
            t.append({"run": "a", "point": i, "controller.robust.type": v, "status": "failed", "error": "x",
                      "run_id": f"r{i}"})
        schema = pq.read_table(t.write_parquet()).schema
    assert schema.field("controller.robust.type").type == pa.string()
    for col in ("rms_force_error", "objective", "wall_time_s", "settling_time"):  # empty in every row
        assert schema.field(col).type == pa.float64(), col
    for col in ("point", "sample", "steps", "seed"):
        assert schema.field(col).type == pa.int64(), col


# ------------------------------------------------------------------ run_id
def test_run_id_does_not_depend_on_where_the_config_or_its_urdf_path_is(tmp_path):
    ids = [t.run_id for t in load_study(PAPER, ["controller.K_fp=50,100"], validate=False).tasks()]
    text = PAPER.read_text()
    (tmp_path / "deep" / "er").mkdir(parents=True)
    moved = tmp_path / "deep" / "er" / "a.yaml"  # the same arm, by an absolute path
    moved.write_text(text.replace("../robots/two_link.urdf", str(ROOT / "robots" / "two_link.urdf")))
    assert [t.run_id for t in load_study(moved, ["controller.K_fp=50,100"], validate=False).tasks()] == ids
    assert len(set(ids)) == 2


def test_run_id_tells_apart_two_urdfs_at_the_same_relative_path(tmp_path):
    ids = [t.run_id for t in load_study(PAPER, validate=False, sets=["controller.K_fp=50"]).tasks()]
    (tmp_path / "configs").mkdir()
    (tmp_path / "robots").mkdir()
    urdf = (ROOT / "robots" / "two_link.urdf").read_text()
    (tmp_path / "robots" / "two_link.urdf").write_text(urdf.replace('<mass value="10', '<mass value="11', 1))
    assert (tmp_path / "robots" / "two_link.urdf").read_text() != urdf
    shutil.copy(PAPER, tmp_path / "configs" / "paper_two_link.yaml")
    other = load_study(tmp_path / "configs" / "paper_two_link.yaml", validate=False, sets=["controller.K_fp=50"])
    assert [t.run_id for t in other.tasks()] != ids


# ------------------------------------------------------------------ run_sweep's finally
class _Engine:
    """An in-process stand-in for engine.Engine: runs each task here."""

    stop_name = None
    workers = 1

    def __init__(self, fail_after: int | None = None):
        self.fail_after = fail_after

    def map_unordered(self, fn, items, *args, lost=None):
        for i, item in enumerate(items):
            if self.fail_after is not None and i >= self.fail_after:
                raise OSError(28, "No space left on device")
            yield i, {"run": item.run, "point": item.point, "sample": item.sample, **item.values,
                      "status": "failed", "error": "x", "run_id": item.run_id}

    def stop(self):
        pass


def test_a_failing_report_does_not_mask_the_sweeps_own_error(tmp_path, monkeypatch):
    from hpf_pin.study import report, sweep

    def broken(*a, **k):
        raise ValueError("the report broke")

    monkeypatch.setattr(report, "write_reports", broken)
    study = load_study(PAPER, ["controller.K_fp=50,100"], validate=False)
    with pytest.raises(OSError, match="No space"):
        sweep.run_sweep(study, tmp_path, _Engine(fail_after=1), progress=False)
    _, rows = read_rows(tmp_path / "results.csv")
    assert len(rows) == 1


def test_every_run_failing_still_writes_summary_and_figure(tmp_path):
    from hpf_pin.study import sweep

    study = load_study(PAPER, ["controller.K_fp=50,100"], validate=False)
    res = sweep.run_sweep(study, tmp_path, _Engine(), progress=False)
    assert res.failed == 2
    assert (tmp_path / "summary.md").is_file() and (tmp_path / "figure.png").is_file()


def test_a_reason_with_newlines_is_one_summary_line():
    from hpf_pin.study.report import summary_markdown

    study = load_study(PAPER, ["controller.K_fp=50"], validate=False)
    md = summary_markdown(study, [{"run": study.runs[0][0], "controller.K_fp": 50, "status": "failed",
                                   "error": "bad\n  value"}])
    assert "- 1 failed: bad value\n" in md


# ------------------------------------------------------------------ tune
class _TuneEngine:
    workers = 2
    stop_name = None  # no Dask event: the runs are not stoppable

    def stop(self):
        pass

    def cancel(self, futures):
        pass

    def result(self, fut):
        return fut.result()

    def __init__(self, fn=None):
        self.fn = fn

    def submit(self, fn, task, *args):
        f = Future()
        f.set_result(self.fn(task) if self.fn else {"run": task.run, "status": "failed", "error": "x",
                                                     "run_id": task.run_id})
        return f


def test_tune_with_every_trial_failing_writes_the_start_config(tmp_path):
    pytest.importorskip("optuna")
    from hpf_pin.study.tune import load_tuning, run_tuning

    res = run_tuning(load_tuning(PAPER, trials=3), tmp_path, _TuneEngine(), progress=False)
    assert res.best is None and res.failed == 3
    text = (tmp_path / "tuned.yaml").read_text()
    assert "none finished with a finite J: the config as given" in text


def test_tune_a_failing_report_does_not_mask_the_error(tmp_path, monkeypatch):
    pytest.importorskip("optuna")
    from hpf_pin.study import tune

    def boom(task):
        raise OSError(28, "No space left on device")

    def broken(*a, **k):
        raise ValueError("the report broke")

    monkeypatch.setattr(tune, "_write_outputs", broken)
    with pytest.raises(OSError, match="No space"):
        tune.run_tuning(tune.load_tuning(PAPER, trials=2), tmp_path, _TuneEngine(boom), progress=False)


def test_tune_an_array_param_trial_0_is_not_told_at_a_value_it_did_not_run(tmp_path):
    pytest.importorskip("optuna")
    from hpf_pin.study import tune

    tuning = tune.load_tuning(PAPER, ["plant.viscous=loguniform(1,10)"], trials=2)
    told = []
    real = tune._study

    def spy(t, *rest):
        study = real(t, *rest)
        orig = study.tell

        def tell(trial, value=None, state=None):
            told.append((trial.number, dict(trial.params), value, state))
            return orig(trial, value, state=state)

        study.tell = tell
        return study

    tuning_rows = {"status": "ok", "rms_force_error_full": 1.0, "rms_position_error_full": 1e-3,
                   "force_amplitude": 10.0}
    tune._study = spy
    try:
        res = tune.run_tuning(tuning, tmp_path, _TuneEngine(lambda task: {**tuning_rows, "run_id": task.run_id}),
                              progress=False)
    finally:
        tune._study = real
    assert res.start is not None
    n0 = [t for t in told if t[0] == 0][0]
    assert n0[2] is None  # not told a J for the sampled viscous value it never ran


# ------------------------------------------------------------------ engine
def test_an_engine_that_fails_to_start_closes_what_it_started(monkeypatch):
    from hpf_pin import engine as E

    closed = []

    class Cluster:
        def __init__(self, *a, **k):
            pass

        def close(self, timeout=None):
            closed.append("cluster")

    def client(*a, **k):
        raise KeyboardInterrupt

    import distributed

    monkeypatch.setattr(distributed, "LocalCluster", Cluster)
    monkeypatch.setattr(distributed, "Client", client)
    with pytest.raises(KeyboardInterrupt):
        with E.Engine(workers=1):
            pass
    assert closed == ["cluster"]


def test_single_value_grid_and_sample_without_set(tmp_path):
    s = load_study(PAPER, ["controller.K_fp=50"], validate=False)
    assert s.points() == [{"controller.K_fp": 50}] and s.size == 1
    s = load_study(PAPER, (), ["controller.K_fp=uniform(40,60)"], n=3, validate=False)
    assert s.points() == [{}] and s.size == 3 and len({t.run_id for t in s.tasks()}) == 3


@pytest.mark.parametrize("sweep", ["{set: [1, 2]}", "{sample: 3}", "{samples: 1.5, sample: {controller.K_fp: "
                                   "uniform(40,60)}}", "{seed: -1, set: {controller.K_fp: [50]}}", "[1]"])
def test_bad_sweep_section_types(tmp_path, sweep):
    from hpf_pin.errors import ConfigError

    cfg = tmp_path / "s.yaml"
    cfg.write_text(f"extends: {PAPER}\nsweep: {sweep}\n")
    with pytest.raises(ConfigError):
        load_study(cfg, validate=False)


def test_path_helpers_round_trip():
    from hpf_pin.study.fields import with_values

    data = {"a": {"b": [[1, 2], [2, 1]]}}
    assert with_values(data, {"a.b.0.1": 5})["a"]["b"] == [[1, 5], [5, 1]]
    assert data["a"]["b"] == [[1, 2], [2, 1]]


def test_a_failed_rows_error_is_one_line():
    from hpf_pin.study.spec import RunTask
    from hpf_pin.study.worker import run_task

    task = RunTask("a", 0, None, {}, None, {}, ".", "r0", error="config.yaml: 2 errors\n  plant.dt: too big")
    assert run_task(task)["error"] == "config.yaml: 2 errors plant.dt: too big"


def test_an_embedded_cluster_too_big_for_the_memory_is_refused():
    from hpf_pin.engine import WORKER_BYTES, check_local_workers
    from hpf_pin.errors import ConfigError

    with pytest.raises(ConfigError, match=r"--workers: 64: .* at most 5 here"):
        check_local_workers(64, available=10 * WORKER_BYTES)
    check_local_workers(1, available=10 * WORKER_BYTES)  # fits: no error
