"""Short closed-loop runs on the paper's scenario, shared by the test modules."""

from __future__ import annotations

import copy
from functools import lru_cache

import numpy as np
import yaml

from hpf_pin.config import CONFIG_DIR, parse_config
from hpf_pin.metrics import error_signals
from hpf_pin.scenario import build_scenario


@lru_cache(maxsize=1)
def _paper() -> dict:
    return yaml.safe_load((CONFIG_DIR / "paper_two_link.yaml").read_text())


def paper_sim(observer=None, controller=None, duration: float = 2.0):
    """A Simulation of the paper's scenario with the given observer / controller mappings."""
    data = copy.deepcopy(_paper())
    if observer is not None:
        data["observer"] = observer
    if controller is not None:
        data["controller"] = controller
    data["simulation"]["duration"] = duration
    return build_scenario(parse_config(data, CONFIG_DIR))


def errors(result, t0: float) -> tuple[float, float]:
    """RMS force error [N] and position error [m] over t >= t0; inf if the run diverged."""
    if result.diverged:
        return float("inf"), float("inf")
    e = error_signals(result.arrays, result.K_minus)
    m = result.arrays["t"] >= t0
    return float(np.sqrt(np.mean(e["force"][m] ** 2))), float(np.sqrt(np.mean(e["position"][m] ** 2)))
