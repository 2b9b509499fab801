"""Each shipped two-link preset meets its accuracy bound (issue 2, item 14).

Full 10 s runs at 1 kHz with observed velocities, RMS over t in [2, 10] s. The same
runs are timed in bench/bench_paper.py.
"""

from __future__ import annotations

import pytest

from hpf_pin.config import load_config, parse_config
from hpf_pin.metrics import compute_metrics
from hpf_pin.scenario import build_scenario

from .conftest import CONFIGS

BOUNDS = {  # config: (RMS force error [N], RMS position error [m])
    "paper_two_link.yaml": (3.0, 5e-3),
    "paper_two_link_smooth.yaml": (0.5, 1e-3),
    "two_link_tuned.yaml": (0.1, 0.3e-3),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(BOUNDS))
def test_preset_meets_its_bound(name):
    cfg = load_config(CONFIGS / name)
    assert cfg.simulation.duration == 10.0 and cfg.simulation.dt == 1e-3
    assert cfg.observer.type == "nno"  # observed velocities, not the oracle
    m = compute_metrics(build_scenario(cfg).run())
    force_bound, pos_bound = BOUNDS[name]
    assert m["diverged"] is None
    assert m["rms_force_error"] <= force_bound
    assert m["rms_position_error"] <= pos_bound
    assert m["steps"] == 10000


@pytest.mark.slow
def test_printed_controller_sign_is_worse(paper_cfg):
    """ERRATA 2: v_c = +rho_c sgn(s^) as printed; the corrected sign is -rho_c sgn(s^)."""
    data = paper_cfg.model_dump(mode="json")
    data["simulation"]["duration"] = 5.0
    right = compute_metrics(build_scenario(parse_config(data, paper_cfg.base_dir)).run())
    data["controller"]["rho"] = -50.0
    printed = compute_metrics(build_scenario(parse_config(data, paper_cfg.base_dir)).run())
    assert printed["rms_position_error"] > 2 * right["rms_position_error"]
