"""The loop's structure: explicit state (copy and restore), update/predict, hooks."""

from __future__ import annotations

import numpy as np
import pytest

from hpf_pin.config import load_config
from hpf_pin.methods import NNOConfig, build_observer
from hpf_pin.observers import ObserverContext
from hpf_pin.scenario import build_scenario

from .conftest import CONFIGS


@pytest.fixture(scope="module")
def sim():
    return build_scenario(load_config(CONFIGS / "two_link_tuned.yaml"))


def _advance(sim, k0: int, k1: int) -> list[np.ndarray]:
    return [sim.period(k).tau for k in range(k0, k1)]


def test_state_restores_the_run_exactly(sim):
    """Copy plant, observer and controller state mid-run; restoring it replays the same torques."""
    sim.reset()
    _advance(sim, 0, 300)  # the networks have learnt something by now
    saved = (sim.plant.q.copy(), sim.plant.v.copy(), sim.plant.t, sim.observer.state(), sim.controller.state())
    assert np.any(saved[3]["W"]) and np.any(saved[4]["W"])
    first = _advance(sim, 300, 400)
    q, v, t, obs, ctrl = saved
    sim.plant.q, sim.plant.v, sim.plant.t = q.copy(), v.copy(), t
    sim.observer.restore(obs)
    sim.controller.restore(ctrl)
    again = _advance(sim, 300, 400)
    assert all(np.array_equal(a, b) for a, b in zip(first, again))


def test_restored_state_is_a_copy(sim):
    sim.reset()
    _advance(sim, 0, 50)
    st = sim.observer.state()
    _advance(sim, 50, 60)
    assert not np.array_equal(st["x2"], sim.observer.x2)  # the saved state did not move with the run


def test_nno_update_completes_the_step_predict_started(two_link_nominal):
    """With innovation 'current', predict holds the model part until the next measurement."""
    q0 = np.array([np.pi / 3, -2 * np.pi / 3])
    obs = build_observer(NNOConfig(robust={"type": "sat", "phi": 1e-3}), ObserverContext(two_link_nominal, 1e-3, q0))
    terms = two_link_nominal.terms(q0, np.zeros(2))
    x2 = obs.x2.copy()
    obs.predict(q0, np.ones(2), np.zeros(2), terms)
    assert np.array_equal(obs.x2, x2)  # nothing integrated yet: the step waits for q_k
    q1 = q0 + 1e-4
    _, v1 = obs.update(q1)
    assert not np.array_equal(v1, x2)
    _, v2 = obs.update(q1)  # a second update with no new predict changes nothing
    assert np.array_equal(v1, v2)


def test_hooks_see_every_period(sim):
    seen = []
    res = sim.run(duration=0.05, hooks=[lambda p: seen.append((p.k, p.t))])
    assert [k for k, _ in seen] == list(range(res.steps)) and res.steps == 50
    assert np.allclose([t for _, t in seen], res["t"])
