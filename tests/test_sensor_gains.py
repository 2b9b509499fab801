"""Auto gains that know the sensors (hpf_pin.sensor_bounds, docs/gains.md "Gains for real sensors").

Exact sensors leave every auto gain exactly as without a ``sensors:`` section; each bound moves the way its
reason says (more delay, a slower drive, a coarser encoder, a tighter rate limit or a slower force reading never
raises the gain it bounds); the observers' noise gains are the exact discrete ones; ``observer.cutoff: auto``
works for the finite difference; ``hpf-pin init ROBOT --sensors PROFILE`` writes the profile and its period,
and refuses an unknown profile in one line. The slow test runs both init cases of the docs and checks their
bounds and the stability check with delays.
"""

from __future__ import annotations

import contextlib
import io
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hpf_pin import sensor_bounds as sb
from hpf_pin.autogains import C_D, C_O, ZETA, design_gains, observer_lag
from hpf_pin.cli import main
from hpf_pin.config import SensorsConfig, load_config, parse_config
from hpf_pin.init import scenario_for
from hpf_pin.init_search import BOUNDS, search_scenario
from hpf_pin.methods import FDConfig
from hpf_pin.scenario import build_environment, build_models, build_scenario
from hpf_pin.sensor_profiles import with_profile
from hpf_pin.stability import check_stability

from .conftest import CONFIGS, TWO_LINK

KEYS = ("K_d", "K_fp", "K_pp", "K_np", "K1", "K2", "cutoff", "rho_c", "phi_c", "rho_o", "phi_o")
DT = 1e-3
_ARM: dict = {}


def _arm():
    """(nominal, kinematics, environment, q0, M0) of the two-link preset, built once."""
    if not _ARM:
        cfg = load_config(CONFIGS / "two_link_tuned.yaml")
        models = build_models(cfg)
        env = build_environment(cfg, models.actual.m)
        q0 = models.actual.from_chart(np.asarray(cfg.robot.q0, dtype=float))
        _ARM.update(nominal=models.nominal, kin=models.kinematics, env=env, q0=q0, M0=models.nominal.mass_matrix(q0))
    return _ARM


def _gains(sensors, observer=None, dt: float = DT):
    a = _arm()
    sc = None if sensors is None else SensorsConfig.model_validate(with_profile({"sensors": sensors})["sensors"])
    return design_gains(a["nominal"], a["kin"], a["env"], a["q0"], dt, sensors=sc, observer=observer)


def w_d(g) -> float:
    """The damping bandwidth of K_d = w_d M0 [rad/s]."""
    return float(g["K_d"][0, 0] / _arm()["M0"][0, 0])


def _loops_not_raised(a, b) -> bool:
    """b's damping bandwidth, force loop crossover w_d + K_fp and static gain w_d K_fp are at most a's (K_fp itself
    may rise where w_d falls: it is sized for the static gain BETA k, within the crossover)."""
    tol = 1 + 1e-12
    return bool(w_d(b) <= w_d(a) * tol and np.all(w_d(b) + b["K_fp"] <= (w_d(a) + a["K_fp"]) * tol)
                and np.all(b.static_gain <= a.static_gain * tol) and b["K_pp"] <= a["K_pp"] * tol)


FD_AUTO = FDConfig(type="fd", cutoff="auto")


# ------------------------------------------------------------------ exact sensors
@pytest.mark.parametrize("exact", [{}, {"seed": 5}, {"actuator": {"delay": 0, "ripple": 0.0}, "force": {"source": "ft"},
                                                      "joint_position": {"counts_per_rev": 0}}])
@pytest.mark.parametrize("observer", [None, FD_AUTO])
def test_exact_sensors_give_the_gains_of_no_sensors_exactly(exact, observer):
    base, g = _gains(None, observer), _gains(exact, observer)
    for key in KEYS:
        assert np.array_equal(np.asarray(g[key]), np.asarray(base[key])), key
    assert np.array_equal(g.static_gain, base.static_gain)


def test_without_sensors_the_formulas_are_the_constants():
    g = _gains(None)
    assert np.array_equal(g["K_d"], (C_D / DT) * _arm()["M0"]) and g["K2"] == (C_O / DT) ** 2
    assert g["cutoff"] == (C_O / DT) / (2.0 * np.pi) and "bounds" not in g.why


# ------------------------------------------------------------------ each bound moves the right way
@settings(max_examples=20, deadline=None)
@given(d=st.integers(0, 5), extra=st.integers(1, 4), lag=st.one_of(st.none(), st.floats(5.0, 500.0)))
def test_more_actuator_delay_never_raises_the_loop_gains(d, extra, lag):
    a = _gains({"actuator": {"delay": d, "bandwidth": lag}})
    b = _gains({"actuator": {"delay": d + extra, "bandwidth": lag}})
    assert _loops_not_raised(a, b)
    if d > 0:  # a delay-bound design: the loop's crossover w_d + K_fp falls strictly
        assert w_d(b) + float(b["K_fp"][0]) < w_d(a) + float(a["K_fp"][0])


@settings(max_examples=20, deadline=None)
@given(f=st.floats(2.0, 1000.0), share=st.floats(0.05, 0.95), d=st.integers(0, 3))
def test_a_slower_drive_never_raises_the_loop_gains(f, share, d):
    a = _gains({"actuator": {"delay": d, "bandwidth": f}})
    b = _gains({"actuator": {"delay": d, "bandwidth": f * share}})
    assert _loops_not_raised(a, b)


@settings(max_examples=20, deadline=None)
@given(bits=st.integers(8, 20), coarser=st.integers(1, 6), noise=st.floats(0.0, 1e-3))
def test_a_coarser_encoder_never_raises_the_observer_bandwidth_or_the_fd_cutoff(bits, coarser, noise):
    fine = {"joint_position": {"counts_per_rev": 2 ** bits, "noise_std": noise}}
    coarse = {"joint_position": {"counts_per_rev": 2 ** max(bits - coarser, 1), "noise_std": noise}}
    a, b = _gains(fine, FD_AUTO), _gains(coarse, FD_AUTO)
    assert b["K2"] <= a["K2"] and b["K1"] <= a["K1"] and b["cutoff"] <= a["cutoff"]
    assert a["K2"] <= (C_O / DT) ** 2 and a["cutoff"] <= C_O / DT / (2 * np.pi)  # never above the constants


def test_a_coarse_encoder_lowers_the_observer_and_widens_its_layer():
    g = _gains({"joint_position": {"counts_per_rev": 256}}, FD_AUTO)
    base = _gains(None, FD_AUTO)
    assert g["K2"] < base["K2"] and g["cutoff"] < base["cutoff"]
    assert g["phi_o"] >= sb.N_SIGMA * (2 * np.pi / 256) / math.sqrt(12.0) > base["phi_o"]


@settings(max_examples=15, deadline=None)
@given(rate=st.floats(1.0, 1e4), share=st.floats(0.05, 0.9))
def test_a_tighter_rate_limit_never_raises_the_loop_gains(rate, share):
    noisy = {"joint_position": {"counts_per_rev": 4096}, "actuator": {"delay": 1}}
    a = _gains({**noisy, "actuator": {"delay": 1, "rate_limit": rate}})
    b = _gains({**noisy, "actuator": {"delay": 1, "rate_limit": rate * share}})
    assert _loops_not_raised(a, b) and np.all(b["K_fp"] <= a["K_fp"] * (1 + 1e-12))  # the scale lowers both


def test_a_rate_limit_below_the_noise_scales_the_loop_gains():
    noisy = {"joint_position": {"counts_per_rev": 4096}}
    free, tight = _gains(noisy), _gains({**noisy, "actuator": {"rate_limit": 1.0}})
    assert w_d(tight) < w_d(free) and "rate limit" in tight.why["bounds"]


@settings(max_examples=15, deadline=None)
@given(f=st.floats(0.5, 200.0), share=st.floats(0.05, 0.9), d=st.integers(0, 10))
def test_a_slower_force_reading_never_raises_k_fp(f, share, d):
    a = _gains({"force": {"lowpass": f, "delay": d}, "actuator": {"delay": 1}})
    b = _gains({"force": {"lowpass": f * share, "delay": d}, "actuator": {"delay": 1}})
    assert np.all(b["K_fp"] <= a["K_fp"]) and w_d(b) == w_d(a)


@pytest.mark.parametrize("force", [{"delay": 1}, {"lowpass": 200.0}])
def test_a_delayed_or_filtered_force_reading_alone_bounds_the_crossover(force):
    """The force feedback closes the loop in contact: a force reading's delay or low-pass, with no drive delay or lag,
    turns the crossover bound on, so w_d + K_fp sits within it (and below the design without sensors)."""
    g, free = _gains({"force": force}), _gains(None)
    assert np.isfinite(g.crossover)
    assert w_d(g) + float(g["K_fp"][0]) <= g.crossover * (1 + 1e-12)
    assert w_d(g) + float(g["K_fp"][0]) < w_d(free) + float(free["K_fp"][0])


@pytest.mark.slow
def test_a_delayed_ft_reading_alone_leaves_the_auto_ur5_loop_stable(tmp_path):
    """ati_ft with no drive delay (the study's case): the auto NNO loop on the UR5 is stable by the check, with a
    delay margin (it was radius 1.015 before the force reading counted in the bound)."""
    import yaml

    data = yaml.safe_load((CONFIGS / "study_sensors_ur5.yaml").read_text())
    data = {**{k: v for k, v in data.items() if k not in ("runs", "sweep")}, "extends": str(CONFIGS / "ur5_table.yaml"),
            "sensors": {"profile": "ati_ft", "actuator": {"delay": 0}}}
    (tmp_path / "ur5_ati_ft.yaml").write_text(yaml.safe_dump(data))
    cfg = load_config(tmp_path / "ur5_ati_ft.yaml")
    rep = check_stability(build_scenario(cfg))
    assert rep.stable and rep.delay_margin_periods >= 1


# ------------------------------------------------------------------ the formulas
def test_crossover_is_the_phase_budget_of_the_delays_and_the_lags():
    g = _gains({"actuator": {"delay": 2}})
    fig = sb.SensorFigures.of(SensorsConfig.model_validate({"actuator": {"delay": 2}}), _arm()["nominal"],
                              _arm()["kin"].jacobian(_arm()["q0"]), _arm()["env"].U_s, DT)
    lag = observer_lag(None, C_O / DT, C_O / DT, DT)
    w_L = sb.loop_crossover(fig, lag)
    assert w_L == pytest.approx(sb.PHASE_LOOP / ((2 + sb.MARGIN_PERIODS) * DT + 2 * ZETA * DT / C_O), rel=1e-12)
    assert w_d(g) == pytest.approx(min(C_D / DT, w_L / 2)) and w_d(g) + float(g["K_fp"][0]) <= w_L * (1 + 1e-12)
    with_lag = sb.SensorFigures(DT, 0, 0, 1, None, 50.0, np.zeros(2), np.zeros(1), np.zeros(1), np.full(2, np.inf))
    w = sb.loop_crossover(with_lag, 0.004)
    assert sb.phase_loss(w, 0.004 + 2 * DT, [2 * np.pi * 50.0]) == pytest.approx(sb.PHASE_LOOP, rel=1e-9)


def test_noise_gains_are_the_discrete_observers():
    a = 1.0 - math.exp(-300.0 * DT)
    assert sb.fd_noise(300.0, DT)[0] == pytest.approx(a / DT * math.sqrt(2.0 / (2.0 - a)), rel=1e-9)
    w, dt = 20.0, 1e-5  # w dt small: the continuous H2 norm sqrt(dt w^3 / (4 zeta))
    assert sb.nno_noise(w, dt, ZETA)[0] == pytest.approx(math.sqrt(dt * w ** 3 / (4 * ZETA)), rel=0.02)
    assert sb.nno_noise(800.0, DT, ZETA)[0] > 1.5 * math.sqrt(DT * 800.0 ** 3 / (4 * ZETA))  # near Nyquist: more


# ------------------------------------------------------------------ observer.cutoff: auto
def test_fd_cutoff_auto_resolves_to_the_observer_bandwidth_and_its_noise_bound():
    data = load_config(CONFIGS / "two_link_tuned.yaml").model_dump(exclude={"base_dir"})
    data["observer"] = {"type": "fd", "cutoff": "auto"}
    sim = build_scenario(parse_config(data, CONFIGS))
    assert sim.config.observer.cutoff == C_O / float(data["simulation"]["dt"]) / (2 * np.pi)
    data["sensors"] = {"joint_position": {"counts_per_rev": 512}}
    coarse = build_scenario(parse_config(data, CONFIGS)).config.observer.cutoff
    assert 0 < coarse < sim.config.observer.cutoff


# ------------------------------------------------------------------ init --sensors
def test_init_with_a_profile_writes_it_and_its_period():
    res = scenario_for(str(TWO_LINK), sensors="ur_eseries")
    assert res.data["sensors"] == {"profile": "ur_eseries"} and res.data["simulation"]["dt"] == 0.002
    assert res.yaml_text.splitlines()[0].startswith(f"# Written by `hpf-pin init {TWO_LINK} --sensors ur_eseries`")
    cfg = parse_config(res.data, ".")
    assert cfg.sensors.force.delay == 1 and cfg.sensors.actuator.delay == 1  # the profile, merged
    assert "sensors" not in scenario_for(str(TWO_LINK)).data


def test_init_refuses_an_unknown_profile_in_one_line(tmp_path):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["init", "ur5", "--sensors", "frank", "--out", str(tmp_path / "x.yaml")])
    lines = err.getvalue().strip().splitlines()
    assert code == 2 and len(lines) == 1 and not (tmp_path / "x.yaml").exists()
    assert lines[0].startswith("hpf-pin: error: --sensors: 'frank': no such sensor profile")
    assert "['franka'," in lines[0] and "ur_eseries" in lines[0]


# ------------------------------------------------------------------ the two cases of the docs
@pytest.mark.slow
@pytest.mark.parametrize("robot,profile", [("ur5", "ur_eseries"), ("panda", "franka")])
def test_init_with_sensors_meets_the_bounds_and_the_check(robot, profile):
    found = search_scenario(robot, sensors=profile, say=lambda line: None)
    best = found.best
    assert found.passes and best.full_run  # judged on the written scenario's whole run
    assert best.force <= BOUNDS["force"] and best.position <= BOUNDS["position"] and best.torque <= BOUNDS["torque"]
    sim = build_scenario(parse_config(found.marked().data, "."))
    rep = check_stability(sim)
    assert rep.stable and rep.settled and rep.delay_margin_periods >= 0
    g, dt = sim.auto_gains, sim.dt
    M0 = sim.nominal.mass_matrix(sim.plant.q0)
    wd = float(g["K_d"][0, 0] / M0[0, 0])
    fig = sb.SensorFigures.of(sim.config.sensors, sim.nominal, sim.kinematics.jacobian(sim.plant.q0), sim.env.U_s, dt)
    w_o = math.sqrt(g["K2"])
    w_L = sb.loop_crossover(fig, observer_lag(sim.config.observer, w_o, w_o, dt))
    assert np.isfinite(w_L) and wd <= w_L / 2 * (1 + 1e-9) and wd + float(np.max(g["K_fp"])) <= w_L * (1 + 1e-9)
