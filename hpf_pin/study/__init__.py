"""Studies of many runs on the Dask engine: ``hpf-pin sweep`` (a grid crossed with Monte-Carlo draws,
:mod:`.spec`, :mod:`.sweep`) and ``hpf-pin tune`` (Optuna, :mod:`.tune`); one results table per study
(:mod:`.table`) and its report (:mod:`.report`)."""
