"""Delays, filters and lags in the stability check, and the delay margin against simulation."""

from __future__ import annotations

import copy
import json
import warnings

import numpy as np
import pytest
import yaml

from hpf_pin.cli import main
from hpf_pin.config import CONFIG_DIR, parse_config
from hpf_pin.errors import DimensionError, HpfPinWarning
from hpf_pin.scenario import build_scenario
from hpf_pin.sensors import Actuator, DelayLine, Encoder, FirstOrderLag, ForceSensor
from hpf_pin.stability import MAX_DELAY_MARGIN, _Loop, check_stability, linearise, longer_delay

DT = 0.001


def _two_link(K_d: float, delay: int | None = None, sensors: dict | None = None, duration: float = 5.0) -> dict:
    """The paper's two-link arm against its wall, driven by HPFTC with the true velocity (oracle) and the damping
    gain K_d, robust terms, learning and disturbance off; ``delay``: sensors.actuator.delay [periods]."""
    d = yaml.safe_load((CONFIG_DIR / "paper_two_link.yaml").read_text())
    d["plant"].pop("disturbance")
    d["observer"] = {"type": "oracle"}
    d["controller"].update(K_d=K_d, rho=0.0, gamma=0.0)
    d["simulation"]["duration"] = duration
    if sensors is not None:
        d["sensors"] = copy.deepcopy(sensors)
    if delay is not None:
        d.setdefault("sensors", {}).setdefault("actuator", {})["delay"] = delay
    return d


def _sim(data: dict):
    return build_scenario(parse_config(copy.deepcopy(data), CONFIG_DIR))


# ------------------------------------------------------------------ the channels' carried state
def test_delay_line_values_round_trip():
    line = DelayLine(3, np.zeros(2))
    for x in ([1.0, 2.0], [3.0, 4.0]):
        line.push(np.array(x))
    assert line.values.tolist() == [[0.0, 0.0], [1.0, 2.0], [3.0, 4.0]]  # next out first
    other = DelayLine(3, np.full(2, 9.0))
    other.values = line.values
    for x in ([5.0, 6.0], [7.0, 8.0], [0.5, 0.5], [0.0, 1.0]):
        assert np.array_equal(line.push(np.array(x)), other.push(np.array(x)))
    other.values = np.arange(10.0).reshape(5, 2)  # a longer line: five periods
    assert other.periods == 5 and other.push(np.zeros(2)).tolist() == [0.0, 1.0]
    assert other.values[-1].tolist() == [0.0, 0.0]
    with pytest.raises(DimensionError, match="delay line"):
        other.values = np.zeros((2, 3))


def test_lag_state_is_settable_in_place():
    lag = FirstOrderLag(10.0, DT, np.zeros(2))
    array = lag.state
    lag.state = np.array([1.0, -1.0])
    assert lag.state is array and lag.state.tolist() == [1.0, -1.0]
    y = lag.step(np.zeros(2))
    assert np.allclose(y, np.exp(-2 * np.pi * 10.0 * DT) * np.array([1.0, -1.0]), rtol=0, atol=1e-15)


def _drive_pair():
    a = Actuator(2, 50.0, 0.0, 300.0, 0.05, 6, dt=DT, n=3)
    return a, a.deterministic()


@pytest.mark.parametrize("kind, states", [("encoder", 1), ("force", 2), ("actuator", 3)])
def test_carried_state_is_the_whole_state(kind, states):
    """Copying a channel's carried_state into a fresh copy makes the two give the same readings from then on."""
    rng = np.random.default_rng(1)
    if kind == "encoder":
        ch = Encoder(0.0, 0.0, np.array([0.1, -0.2]), 3, None, n=2)
        fresh = ch.deterministic()
        feed = lambda c, x: c.measure(x)  # noqa: E731
        size = 2
    elif kind == "force":
        ch = ForceSensor(0.0, 0.5, 0.0, 0.0, 40.0, 20.0, 2, DT, None, m=3).deterministic()
        fresh = ch.deterministic()
        feed = lambda c, x: c.measure(x)  # noqa: E731
        size = 3
    else:
        ch, fresh = _drive_pair()
        theta = np.array([0.3, -0.2, 1.0])
        feed = lambda c, x: c.apply(x, theta)  # noqa: E731
        size = 3
    for _ in range(7):
        feed(ch, rng.normal(size=size) * 30.0)
    assert len(ch.carried_state()) == len(fresh.carried_state()) == states  # delay; low-pass; lag, rate limit
    for (o, a), (o2, a2) in zip(ch.carried_state(), fresh.carried_state()):
        setattr(o2, a2, getattr(o, a))
    for _ in range(6):
        x = rng.normal(size=size) * 30.0
        assert np.array_equal(feed(ch, x), feed(fresh, x))


def test_deterministic_copies_drop_noise_and_quantisation_only():
    rng = np.random.default_rng(0)
    enc = Encoder(0.01, 0.002, 0.05, 1, rng, n=2).deterministic()
    enc.reset(np.zeros(2))
    enc.measure(np.array([0.1234567, 1.0]))
    assert np.array_equal(enc.measure(np.zeros(2)), np.array([0.1234567, 1.0]) + 0.05)  # bias and delay kept
    fs = ForceSensor(0.3, 1.0, 0.1, 0.5, 2.5, None, 0, DT, np.random.default_rng(2), m=1).deterministic()
    assert fs.measure(np.array([1.3])).tolist() == [2.3] and fs.measure(np.array([9.0])).tolist() == [2.5]
    act = Actuator(0, None, 0.25, None, 0.0, dt=DT, n=1).deterministic()
    assert act.apply(np.array([0.1]), np.zeros(1)).tolist() == [0.1]  # no rounding to 0.25


# ------------------------------------------------------------------ the check through the layer
def test_ideal_check_is_the_exact_layer_check():
    """Without a sensors section the state is the plant's, the observer's and the controller's alone; a layer
    that changes nothing (exact channels, no delay) adds held states and gives the same radii."""
    ideal = _Loop(_sim(_two_link(1000.0)), contact=True)
    assert [a for _, a, _ in ideal.fields] == ["q", "v"] and not ideal.sensed
    r0 = check_stability(_sim(_two_link(1000.0)), margin=False)
    r1 = check_stability(_sim(_two_link(1000.0, sensors={"seed": 0})), margin=False)
    assert r0.stable and r1.stable  # central differences at eps = 1e-7 carry ~1e-7 of rounding in a radius
    assert abs(r0.spectral_radius - r1.spectral_radius) < 1e-6
    assert abs(r0.free_space_radius - r1.free_space_radius) < 1e-6
    assert r0.contact_force == r1.contact_force  # the same settled run


def test_franka_profile_check_sees_its_filters():
    """The Franka profile's 10 Hz force low-pass, 100 Hz command lag and one period of actuator delay move the
    radius; noise and quantisation do not; the rate limiter is inert at the equilibrium."""
    franka = {"profile": "franka", "actuator": {"rate_limit": None}}  # its 1000 N m/s loses the wall here
    ideal = check_stability(_sim(_two_link(200.0)), margin=False)
    rep = check_stability(_sim(_two_link(200.0, sensors=franka)), margin=False)
    assert rep.stable and rep.settled and abs(rep.spectral_radius - ideal.spectral_radius) > 1e-4
    again = check_stability(_sim(_two_link(200.0, sensors=franka)), margin=False)
    assert again.spectral_radius == rep.spectral_radius and again.free_space_radius == rep.free_space_radius
    noisy = copy.deepcopy(franka)
    noisy.update(seed=7, joint_position={"counts_per_rev": 4096})
    noisy["force"] = {"torque_noise_std": 0.5, "resolution": 0.2}
    assert check_stability(_sim(_two_link(200.0, sensors=noisy)), margin=False).spectral_radius == rep.spectral_radius
    limited = copy.deepcopy(franka)
    limited["actuator"]["rate_limit"] = 1.0e5  # [N m/s]: a limiter that never saturates here
    loop = _Loop(_sim(_two_link(200.0, sensors=limited)), contact=True)
    names = [(type(o).__name__, a) for o, a, _ in loop.fields]
    for field in (("FirstOrderLag", "state"), ("DelayLine", "values"), ("Actuator", "rate_memory"), ("_Loop", "q_m"),
                  ("_Loop", "F_m")):
        assert field in names
    assert names.count(("FirstOrderLag", "state")) == 2  # the force low-pass and the command lag
    rl = check_stability(_sim(_two_link(200.0, sensors=limited)), margin=False)
    assert abs(rl.spectral_radius - rep.spectral_radius) < 1e-6


def test_longer_delay_is_the_linearisation_of_the_longer_line():
    loop = _Loop(_sim(_two_link(1000.0, sensors={"profile": "ur_eseries"})), contact=True)
    loop.settle(1.0)
    loop.freeze()
    assert loop.equilibrium()
    loop.add_actuator_delay(1)
    A = linearise(loop)
    longer = copy.deepcopy(loop)
    longer.add_actuator_delay(3)
    numerical = linearise(longer)
    assert numerical.shape == (len(A) + 3 * 2,) * 2
    assert np.allclose(longer_delay(loop, A, 3), numerical, rtol=0, atol=1e-6)
    z = longer.get()  # the new slots hold the equilibrium command: still an equilibrium
    assert np.abs(longer.minus(longer.step_map(z), z)).max() < 1e-8


def test_margin_counts_on_top_of_the_layers_own_delay():
    base = check_stability(_sim(_two_link(3000.0)))
    one = check_stability(_sim(_two_link(3000.0, delay=1)))
    assert base.delay_margin_periods == 2 and one.delay_margin_periods == 1
    assert check_stability(_sim(_two_link(3000.0)), margin=False).delay_margin_periods is None
    unstable = check_stability(_sim(_two_link(3000.0, delay=3)))
    assert not unstable.stable and unstable.delay_margin_periods == -1
    assert MAX_DELAY_MARGIN == 20


@pytest.mark.slow
def test_delay_margin_is_where_runs_start_to_diverge():
    """K_d = 3000 on the two-link arm: stable at zero delay, unstable by the check from 3 periods of actuator delay,
    and the 5 s runs diverge from 3 periods on, not before."""
    rep = check_stability(_sim(_two_link(3000.0)))
    d = rep.delay_margin_periods + 1
    assert rep.stable and d == 3
    assert check_stability(_sim(_two_link(3000.0, delay=d - 1)), margin=False).stable
    assert not check_stability(_sim(_two_link(3000.0, delay=d)), margin=False).stable
    diverged = []
    for delay in range(d + 2):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HpfPinWarning)
            diverged.append(_sim(_two_link(3000.0, delay=delay)).run().diverged is not None)
    assert diverged == [False] * d + [True, True]
    assert diverged.index(True) == rep.delay_margin_periods + 1


def test_inspect_reports_the_delay_margin(tmp_path, capsys):
    path = tmp_path / "two_link_kd3000.yaml"
    data = _two_link(3000.0)
    data["robot"]["urdf"] = str((CONFIG_DIR / data["robot"]["urdf"]).resolve())
    path.write_text(yaml.safe_dump(data))
    assert main(["inspect", "--json", str(path)]) == 0
    assert json.loads(capsys.readouterr().out)["delay_margin_periods"] == 2
    assert main(["inspect", str(path)]) == 0
    assert "delay margin: 2 periods of extra actuator delay" in capsys.readouterr().out
