"""The sensor layer in the loop: what the observer and the controller see, what the log and metrics hold."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml

from hpf_pin.config import CONFIG_DIR, parse_config
from hpf_pin.metrics import compute_metrics
from hpf_pin.scenario import build_scenario

OLD_KEYS = ("t", "q", "v", "q_hat", "q_tilde", "v_hat", "tau", "tau_e", "tau_cmd", "X", "X_d", "F", "F_d", "F_e",
            "s_hat", "manipulability")


def _sim(sensors=None, duration=0.4, observer=None, settle_time=None):
    data = yaml.safe_load((CONFIG_DIR / "paper_two_link.yaml").read_text())
    data["simulation"]["duration"] = duration
    if settle_time is not None:
        data["simulation"]["settle_time"] = settle_time
    if sensors is not None:
        data["sensors"] = copy.deepcopy(sensors)
    if observer is not None:
        data["observer"] = observer
    return build_scenario(parse_config(data, CONFIG_DIR))


def _forbid(*targets):
    def boom(*a, **kw):
        raise AssertionError("the sensor layer ran without a sensors section")
    for obj, name in targets:
        setattr(obj, name, boom)


def test_ideal_layer_is_todays_loop_bit_for_bit():
    """No sensors section: nothing of the layer runs, and the log is the one of the plain data flow
    measure -> update -> control -> predict -> step, bit for bit; q_m, F_m, F_ctrl are q, F_e, F."""
    sim = _sim()
    assert sim.sensors.ideal
    _forbid((sim, "sense"), (sim, "sensed_period"), (sim.sensors, "measure"), (sim.sensors, "actuate"))
    res = sim.run()
    ref = _sim()
    ref.reset()
    taus, qs = [], []
    for k in range(res.steps):  # the loop as it was before the layer
        q, F_e = ref.plant.measure()
        q_hat, v_hat = ref.observer.update(q)
        p = ref.control(k, k * ref.dt, q, F_e, q_hat, v_hat, ref.runtime.reference(k))
        ref.observer.predict(q, p.tau, p.tau_e, p.terms)
        ref.plant.step(p.tau, ref.dt)
        taus.append(p.tau)
        qs.append(q)
    assert np.array_equal(res["tau"], np.array(taus)) and np.array_equal(res["q"], np.array(qs))
    assert np.array_equal(res["q_m"], res["q"]) and np.array_equal(res["F_m"], res["F_e"])
    assert np.array_equal(res["F_ctrl"], res["F"])
    assert set(OLD_KEYS) <= set(res.arrays)
    assert res.timing == {}


EXACT = {"profile": "ideal", "seed": 5, "joint_position": {"counts_per_rev": 0, "noise_std": [0.0, 0.0]},
         "force": {"source": "joint_torque", "torque_noise_std": 0.0, "saturation": None},
         "actuator": {"ripple": 0.0, "ripple_per_rev": 3}}  # fields that change nothing


@pytest.mark.parametrize("sensors", [{"profile": "ideal"}, EXACT], ids=["ideal", "exact-fields"])
def test_an_exact_sensors_section_is_the_run_without_one_bit_for_bit(sensors):
    """The ideal profile, or any section whose every channel is exact, gives the ideal layer: the loop takes
    the exact path (the layer is never called) and every logged array equals the run without a section."""
    sim = _sim(sensors, duration=0.3)
    assert sim.sensors.ideal and sim.config.sensors is not None
    _forbid((sim, "sense"), (sim, "sensed_period"), (sim.sensors, "measure"), (sim.sensors, "actuate"))
    res, ref = sim.run(), _sim(duration=0.3).run()
    assert set(res.arrays) == set(ref.arrays)
    for key in ref.arrays:
        assert np.array_equal(res[key], ref[key]), key
    assert compute_metrics(res)["rms_force_error_full"] == compute_metrics(ref)["rms_force_error_full"]


@pytest.mark.parametrize("section, field, value", [
    ("joint_position", "counts_per_rev", [0, 4096]), ("joint_position", "step", 1e-6),
    ("joint_position", "noise_std", 1e-6), ("joint_position", "bias", [0.0, 1e-6]), ("joint_position", "delay", 1),
    ("force", "noise_std", 0.1), ("force", "bias", -0.1), ("force", "drift", 0.01), ("force", "resolution", 0.1),
    ("force", "saturation", 1000.0), ("force", "lowpass", 500.0), ("force", "delay", 1),
    ("actuator", "delay", 1), ("actuator", "bandwidth", 500.0), ("actuator", "resolution", 1e-3),
    ("actuator", "rate_limit", 1e6), ("actuator", "ripple", 0.01), ("actuator", "adds_gravity", True)])
def test_one_inexact_field_makes_the_layer_sensed(section, field, value):
    sim = _sim({"profile": "ideal", section: {field: value}}, duration=0.05)
    assert not sim.sensors.ideal
    assert not getattr(sim.sensors, {"joint_position": "encoder"}.get(section, section)).exact


def test_joint_torque_noise_makes_the_force_sensed():
    sim = _sim({"force": {"source": "joint_torque", "torque_noise_std": [0.0, 0.01]}}, duration=0.05)
    assert not sim.sensors.ideal and not sim.sensors.force.exact and sim.sensors.encoder.exact


ENC = {"seed": 3, "joint_position": {"counts_per_rev": 4096},
       "force": {"noise_std": 0.5}}


def test_encoder_grid_force_noise_and_true_metrics():
    res = _sim(ENC, duration=1.0, settle_time=0.2).run()
    assert res.diverged is None
    step = 2 * np.pi / 4096
    counts = res["q_m"] / step
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6  # on the grid
    assert np.max(np.abs(res["q_m"] - res["q"])) <= step / 2 + 1e-12  # rounding: within half a step
    assert np.any(res["q_m"] != res["q"])
    e = res["F_m"] - res["F_e"]
    N = e.shape[0]
    assert np.allclose(np.std(e, axis=0), 0.5, rtol=0.1)  # N = 1000 per axis: std within ~2.2 % (1 sigma)
    assert np.all(np.abs(np.mean(e, axis=0)) < 4 * 0.5 / np.sqrt(N))
    # the metrics come from the true state: F is U_s^T F_e, X the actual arm at the true q
    sim = _sim(ENC)
    U_s, robot = sim.env.U_s, sim.plant.robot
    assert np.allclose(res["F"], res["F_e"] @ U_s, rtol=0, atol=1e-12)
    for k in (0, 300, 999):
        assert np.allclose(res["X"][k], robot.ee_position(robot.from_chart(res["q"][k])), rtol=0, atol=1e-12)
    assert np.allclose(res["F_ctrl"], res["F_m"] @ U_s, rtol=0, atol=1e-9)
    m = compute_metrics(res)
    e_true = np.linalg.norm(res["F"] - res["F_d"], axis=1)[res["t"] >= 0.2 - 1e-12]
    assert m["rms_force_error"] == pytest.approx(np.sqrt(np.mean(e_true ** 2)), rel=1e-12)
    assert m["rms_force_error_measured"] != m["rms_force_error"]
    assert m["rms_force_error_measured"] > m["rms_force_error"]  # 0.5 N of white noise on top


def test_same_seed_same_run_other_seed_differs():
    a, b = _sim(ENC, 0.2).run(), _sim(ENC, 0.2).run()
    c = _sim({**ENC, "seed": 4}, 0.2).run()
    assert np.array_equal(a["F_m"], b["F_m"]) and np.array_equal(a["tau"], b["tau"])
    assert not np.array_equal(a["F_m"], c["F_m"])


BIASED = {"seed": 1, "joint_position": {"bias": 0.02, "delay": 1},
          "force": {"bias": 7.0, "source": "joint_torque", "torque_noise_std": 0.1},
          "actuator": {"ripple": 0.3, "bandwidth": 50.0}}


def test_observer_and_controller_see_only_measurements_and_their_command():
    """Large biases make the measured q, F and the applied tau far from the true ones: every argument the
    observer and the controller receive is the measured one (or the command), none the true one."""
    sim = _sim(BIASED, duration=0.3)
    seen = {"update": [], "predict": [], "step": []}
    obs, ctl = sim.observer, sim.controller
    up, pr, st = obs.update, obs.predict, ctl.step
    obs.update = lambda q: (seen["update"].append(q.copy()), up(q))[1]
    obs.predict = lambda q, tau, tau_e, terms: (seen["predict"].append((q.copy(), tau.copy(), tau_e.copy())),
                                                pr(q, tau, tau_e, terms))[1]
    ctl.step = lambda t, q, v_hat, F, tau_e, terms, ref: (seen["step"].append((q.copy(), F.copy(), terms.X.copy())),
                                                          st(t, q, v_hat, F, tau_e, terms, ref))[1]
    res = sim.run()
    assert res.diverged is None and res.steps == 300
    robot, U_s = sim.plant.robot, sim.env.U_s
    q_m, q, F_m = res["q_m"], res["q"], res["F_m"]
    assert np.all(np.abs(q_m[1:] - q[:-1] - 0.02) < 1e-12)  # bias, one period late
    assert np.min(np.abs(F_m - res["F_e"]).max(axis=1)) > 3.0
    assert np.min(np.abs(res["tau"] - res["tau_cmd"]).max(axis=1)[10:]) > 1e-3  # the actuator acts
    for k in range(res.steps):
        assert np.array_equal(seen["update"][k], q_m[k])
        pq, ptau, ptau_e = seen["predict"][k]
        assert np.array_equal(pq, q_m[k]) and np.array_equal(ptau, res["tau_cmd"][k])  # the command, not tau
        assert np.array_equal(ptau_e, res["tau_e"][k])
        cq, cF, cX = seen["step"][k]
        assert np.array_equal(cq, q_m[k]) and np.allclose(cF, F_m[k] @ U_s, rtol=0, atol=1e-12)
        assert np.allclose(cX, sim.kinematics.ee_position(robot.from_chart(q_m[k])), rtol=0, atol=1e-12)
    # what they saw is not the truth
    assert not np.allclose(np.array(seen["update"]), q, atol=1e-3)
    assert not np.allclose(np.array([s[1] for s in seen["step"]]), res["F"], atol=1.0)


def test_oracle_observer_is_the_documented_exception():
    """The oracle reads the plant's true velocity by design, whatever the encoders say."""
    res = _sim(BIASED, duration=0.1, observer={"type": "oracle"}).run()
    assert np.array_equal(res["v_hat"], res["v"])
    assert np.all(np.abs(res["q_m"][1:] - res["q"][:-1] - 0.02) < 1e-12)


def test_timing_split_has_the_sensors():
    res = _sim(ENC, duration=0.05).run(timing=True)
    assert res.timing["sensors_us"] > 0
    ideal = _sim(duration=0.05).run(timing=True)
    assert ideal.timing["sensors_us"] == 0.0


def test_run_figure_draws_the_measured_force_only_when_it_differs():
    from hpf_pin.plots import build_figure

    sensed, ideal = _sim(ENC, duration=0.1).run(), _sim(duration=0.1).run()

    def labels(res):
        fig = build_figure([("run", res.arrays)], res.K_minus)
        return [ln.get_label() for ln in fig.axes[1].get_lines()]

    assert "F measured" in labels(sensed)
    assert not any("measured" in lb for lb in labels(ideal))


@pytest.mark.parametrize("preset", ["paper_two_link", "panda_wall"])
def test_plant_measured_kinematics_are_the_arms_own(preset):
    """The true X, J the sensed loop takes from the plant's measurement equal the actual arm's at q, bit for bit."""
    data = yaml.safe_load((CONFIG_DIR / f"{preset}.yaml").read_text())
    sim = build_scenario(parse_config(data, CONFIG_DIR))
    plant, robot = sim.plant, sim.plant.robot
    plant.reset()
    for _ in range(20):
        q, _ = plant.measure()
        X, J = plant.measured_kinematics()
        X2, J2 = robot.kinematics(q, plant.v, False)[:2]
        assert np.array_equal(X, X2) and np.array_equal(J, J2)
        plant.step(np.full(robot.n, 0.5), sim.dt)
    assert not np.allclose(X, robot.ee_position(plant.q0))  # the arm moved


@pytest.mark.parametrize("profile, duration", [("franka", 0.7), ("hobby_servo", 1.0)])
def test_profiles_run_on_the_two_link_arm(profile, duration):
    """A profile's run completes; q_m lies on its encoders' grid and F_m carries its noise (and grid).
    (The paper's NNO gains with the Franka profile's 100 Hz actuator lag diverge at t = 0.8 s: 0.7 s here.)"""
    sim = _sim({"profile": profile}, duration=duration)
    res = sim.run()
    sc = sim.config.sensors
    assert res.diverged is None and res.steps == round(duration / sim.dt)
    step = 2 * np.pi / np.asarray(sc.joint_position.counts_per_rev, dtype=float)
    counts = res["q_m"] / step
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6 and np.any(res["q_m"] != res["q"])
    late = res["t"] >= 0.5
    resid = np.diff(res["F_m"][late], axis=0)  # the noise shows period to period
    assert np.all(np.std(resid, axis=0) > 0)
    if sc.force.resolution:
        grid = res["F_m"] / sc.force.resolution
        assert np.max(np.abs(grid - np.round(grid))) < 1e-6


@pytest.mark.slow
@pytest.mark.parametrize("profile", ["franka", "hobby_servo"])
def test_profiles_complete_the_two_link_preset_with_finite_differences(profile):
    """On the paper's two-link preset with the FD observer (compare_observers' FD+HPFTC run), a profile's
    6 s run completes, with q_m on its encoders' grid and F_m noisy. (The paper's NNO gains diverge under
    both profiles, and under the Franka profile's 1000 N m/s rate limit the sgn terms lose contact:
    docs/sensors.md, "Observers under each profile".)"""
    data = yaml.safe_load((CONFIG_DIR / "paper_two_link.yaml").read_text())
    data["simulation"]["duration"] = 6.0
    data["plant"]["substeps"] = 4
    data["observer"] = {"type": "fd", "cutoff": 50.0}
    data["sensors"] = {"profile": profile}
    sim = build_scenario(parse_config(data, CONFIG_DIR))
    res = sim.run()
    assert res.diverged is None and res.steps == round(sim.duration / sim.dt)
    step = 2 * np.pi / np.asarray(sim.config.sensors.joint_position.counts_per_rev, dtype=float)
    counts = res["q_m"] / step
    assert np.max(np.abs(counts - np.round(counts))) < 1e-6 and np.any(res["q_m"] != res["q"])
    assert np.all(np.std(np.diff(res["F_m"][res["t"] >= 2.0], axis=0), axis=0) > 0)


def test_a_second_run_of_one_simulation_draws_the_same_noise():
    """Every run starts the noise streams where they started: running one Simulation again (as the
    stability check and then the run do) gives the same log as a fresh build."""
    sim = _sim({"seed": 3, "joint_position": {"counts_per_rev": 2 ** 16, "noise_std": 1e-4},
                "force": {"noise_std": 0.5, "drift": 0.1}}, duration=0.2)
    first, second = sim.run(), sim.run()
    for key in ("q_m", "F_m", "tau"):
        assert np.array_equal(first[key], second[key]), key


def test_a_drive_that_adds_gravity_rate_limits_the_command_without_it():
    """actuator.adds_gravity (Franka's interface): the chain acts on tau_cmd - G0(q_m) and the arm adds its own
    G(q). The applied torque less the arm's G(q) changes by at most rate_limit dt per period and follows
    tau_cmd - G0(q_m) (what the controller sent, less its gravity term) when the limit is wide."""
    rate = 200.0  # [N m/s]
    tight = _sim({"actuator": {"adds_gravity": True, "rate_limit": rate}}, duration=0.3)
    res = tight.run()
    G = np.array([tight.plant.robot.gravity(q) for q in res["q"]])
    drive = res["tau"] - G  # what left the drive's chain
    assert np.abs(np.diff(drive, axis=0)).max() <= rate * tight.dt * (1 + 1e-9)
    assert np.abs(drive[0]).max() <= rate * tight.dt * (1 + 1e-9)  # from rest at zero: the arm holds itself
    wide = _sim({"actuator": {"adds_gravity": True}}, duration=0.3)
    res = wide.run()
    G = np.array([wide.plant.robot.gravity(q) for q in res["q"]])
    G0 = np.array([wide.nominal.gravity(q) for q in res["q_m"]])
    assert np.allclose(res["tau"] - G, res["tau_cmd"] - G0, atol=1e-9)
    assert not np.allclose(G, G0, atol=1.0)  # the nominal arm's gravity differs: the test can tell them apart
    assert not wide.sensors.ideal and wide.sensors.adds_gravity
