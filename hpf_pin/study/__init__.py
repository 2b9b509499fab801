"""Studies of many runs on the Dask engine: ``hpf-pin sweep`` (a grid crossed with Monte-Carlo draws,
:mod:`.spec`, :mod:`.sweep`) and ``hpf-pin tune`` (Optuna, :mod:`.tune`); one results table per study
(:mod:`.table`) and its report (:mod:`.report`).

    >>> from hpf_pin.engine import Engine
    >>> from hpf_pin.study import load_study, run_sweep
    >>> study = load_study("configs/paper_two_link.yaml", ["controller.K_fp=50,100"], duration=2.0)
    >>> with Engine(workers=2) as engine:          # in a script: under if __name__ == "__main__"
    ...     outcome = run_sweep(study, "runs/kfp", engine, progress=False)
"""

from .spec import RunTask, Study, load_study, run_id
from .sweep import SweepOutcome, run_sweep
from .tune import TuneOutcome, Tuning, load_tuning, run_tuning
from .worker import objective, run_task

__all__ = ["Study", "RunTask", "load_study", "run_id", "run_sweep", "SweepOutcome", "Tuning", "TuneOutcome",
           "load_tuning", "run_tuning", "run_task", "objective"]
