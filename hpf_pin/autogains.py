"""Gains derived from the nominal model: what ``auto`` means in a config.

Every ``auto`` gain is computed once, at q0, from the nominal model M0(q0), the task
Jacobian J(q0), the contact stiffness k, the control period dt and the URDF's limits.
The formulas and their reasons are in docs/gains.md; in short:

- damping: K_d = w_d M0(q0), so that every coupled mode of dt M0^-1 K_d sits at
  w_d dt = C_D (a fraction of the period's Nyquist limit, for the discrete loop);
- force loop: K_fp from the task-space inertia along the force directions,
  Lambda_F = (U^T J M0^-1 J^T U)^-1: the loop's static gain (task damping w_d Lambda_F
  times K_fp) is made BETA times the surface stiffness k, capped at C_F / dt;
- position loop: K_pp = C_P / dt; null-space posture gain K_np = K_pp / 5;
- observer: a bandwidth w_o = C_O / dt with K2 = w_o^2 and K1 = 2 ZETA w_o;
- C_D and C_O are the config's ``auto_gains.damping_bandwidth`` and ``auto_gains.observer_bandwidth``
  when given;
- robust gains: per joint, rho_c = R_C tau_max (tau_max the effort limit: ``robot.effort_limit``
  if given, else the URDF's), so that
  no robust term alone can saturate a joint, and rho_o = R_O tau_max / M0_ii [rad/s^2];
  their boundary layers make the slope inside the layer a fraction of the linear gain
  (phi_c = rho_c / (SLOPE w_d M0_ii), phi_o = rho_o / (SLOPE K2));
- RBF ranges: q over the URDF's position limits (within q0 +- pi), v over +- the URDF's
  velocity limits;
- the finite difference's ``cutoff``: w_c / (2 pi) with w_c = C_O / dt;
- with a ``sensors:`` section, each of these within the bounds of :mod:`hpf_pin.sensor_bounds`: the
  encoder's noise bounds w_o and w_c, the delays and lags (with the observer's lag) the loops'
  crossover w_L (w_d = min(C_D / dt, w_L / 2), K_fp and K_pp <= w_L - w_d), the force reading the
  force mode, the rate limit the noise-driven torque change, and the noise widens the boundary
  layers; exact sensors change nothing.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from . import sensor_bounds as sb
from .errors import ConfigError
from .sensor_bounds import SensorFigures

__all__ = ["AutoGains", "design_gains", "resolve_auto", "has_auto", "effort_limits"]

C_D = 0.3  # w_d dt: damping-loop bandwidth per period [-]
C_O = 0.3  # w_o dt: observer bandwidth per period [-]
ZETA = 0.7  # observer damping ratio [-]
C_F = 0.5  # K_fp dt cap [-]
C_P = 0.05  # K_pp dt [-]
BETA = 30.0  # force loop's static gain over the surface stiffness [-]
R_C = 0.02  # controller robust gain per unit effort limit [-]
R_O = 0.02  # observer robust gain per unit effort limit [-]
SLOPE = 0.5  # robust term's slope in its layer, per unit linear gain [-]


class AutoGains(dict):
    """The derived gains by name (numpy arrays or floats), with a one-line rationale each."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.why: dict[str, str] = {}
        self.static_gain = np.zeros(0)  # w_d Lambda_F K_fp / k per force direction [-]
        self.crossover = float("inf")  # the sensors' bound w_L on the loops' crossover w_d + K_fp [rad/s]


def effort_limits(robot, q0: np.ndarray) -> np.ndarray:
    """URDF effort limits [N m]; where the URDF gives none, 2 |G(q0)| + 1 N m stands in."""
    e = np.asarray(robot.effort_limit, dtype=float)
    if np.all(np.isfinite(e)):
        return e
    return np.where(np.isfinite(e), e, 2.0 * np.abs(robot.gravity(q0)) + 1.0)


def design_gains(nominal, kinematics, env, q0: np.ndarray, dt: float,
                 effort: Optional[np.ndarray] = None, c_d: float = C_D, c_o: float = C_O,
                 sensors=None, observer=None) -> AutoGains:
    """Every auto gain of the NNO and the hybrid controllers for this arm, task and period; ``c_d`` and
    ``c_o`` [-] are the damping loop's and the observer's bandwidths per period (w dt). ``sensors`` (a
    SensorsConfig, or None: exact measurements) bounds them by its delays, lags, noise and rate limit
    (:mod:`hpf_pin.sensor_bounds`); ``observer`` (the observer's config section) says whose lag the loop sees."""
    M0 = nominal.mass_matrix(q0)
    J = kinematics.jacobian(q0)
    tau_max = effort_limits(nominal, q0) if effort is None else np.asarray(effort, dtype=float)
    fig = None if sensors is None else SensorFigures.of(sensors, nominal, J, env.U_s, dt)
    M_ii = np.diag(M0)
    g = AutoGains()
    w_o, cutoff = c_o / dt, c_o / dt
    if fig is not None:
        w_o, cutoff, w_L = _observer_and_crossover(g, fig, M0, J, env, tau_max, w_o, observer)
    w_d = c_d / dt
    if fig is not None and w_d > w_L / 2.0:
        w_d = w_L / 2.0
        g.why["bounds"] += f"; w_d = w_L / 2 = {w_d:.4g} rad/s"
    U = env.U_s  # (m, s)
    A_F = U.T @ J @ np.linalg.solve(M0, J.T) @ U  # (s, s) = Lambda_F^-1 [1/kg]
    lam_F = 1.0 / np.diag(A_F)  # task inertia along each force direction [kg]
    k = np.linalg.svd(env.K_e, compute_uv=False)[:env.s]  # surface stiffness per force direction [N/m]
    K_fp = np.minimum(BETA * k / (w_d * lam_F), C_F / dt)
    K_pp = C_P / dt
    if fig is not None:
        w_d, K_fp, K_pp = _sensor_loop_bounds(g, fig, M0, J, U, k, w_d, K_fp, K_pp, w_L, w_o, cutoff, observer)
    g["K_d"] = w_d * M0
    g.why["K_d"] = f"w_d M0(q0), w_d = {w_d:.4g} rad/s (w_d dt = {c_d if w_d == c_d / dt else w_d * dt:.4g})"
    g["K_fp"] = K_fp
    g.static_gain = w_d * lam_F * K_fp / k  # the force loop's static gain over the surface stiffness [-]
    g.why["K_fp"] = (f"min(BETA k / (w_d Lambda_F), C_F/dt): Lambda_F = {np.round(lam_F, 4).tolist()} kg, "
                     f"k = {k.tolist()} N/m; static gain / k = {np.round(w_d * lam_F * K_fp / k, 3).tolist()}")
    g["K_pp"] = K_pp
    g.why["K_pp"] = f"C_P / dt = {C_P / dt:.4g} 1/s" if K_pp == C_P / dt else f"w_L - w_d = {K_pp:.4g} 1/s"
    g["K_np"] = g["K_pp"] / 5.0
    g.why["K_np"] = "K_pp / 5"
    g["K2"] = w_o * w_o
    g["K1"] = 2.0 * ZETA * w_o
    g.why["K1"] = g.why["K2"] = f"observer bandwidth w_o = {w_o:.4g} rad/s, damping {ZETA:g}"
    g["cutoff"] = cutoff / (2.0 * np.pi)  # [Hz] the finite difference's, at the observer's bandwidth
    if _kind(observer) == "fd":
        g.why["cutoff"] = f"w_c / (2 pi), w_c = {cutoff:.4g} rad/s (the observer bandwidth, or its noise bound)"
    g["rho_c"] = R_C * tau_max
    g["phi_c"] = float(np.max(g["rho_c"] / (SLOPE * w_d * M_ii)))
    g["rho_o"] = R_O * tau_max / M_ii
    g["phi_o"] = float(np.max(g["rho_o"] / (SLOPE * g["K2"])))
    g.why["rho_c"] = f"{R_C:g} x the effort limit per joint [N m]"
    g.why["rho_o"] = f"{R_O:g} x the effort limit / M0_ii per joint [rad/s^2]"
    if fig is not None:
        _sensor_layers(g, fig, M0, J, U, k, w_d, K_fp, w_o, cutoff, observer)
    return g


# ------------------------------------------------------------------ sensors (docs/gains.md, "Gains for real sensors")
def _kind(observer) -> str:
    return "nno" if observer is None else str(observer.type)


def observer_lag(observer, w_o: float, cutoff: float, dt: float) -> float:
    """The velocity lag [s] of the observer the loop sees, behind a steadily accelerating joint: the NNO's K1 / K2
    at its bandwidth w_o [rad/s], the finite difference's at its cut-off [rad/s] (``auto``: ``cutoff``), the
    HGO's eps alpha1 / alpha2, none for the oracle."""
    kind = _kind(observer)
    if kind == "nno":
        return sb.nno_lag(w_o, ZETA)
    if kind == "fd":
        w_c = cutoff if _is_auto(observer.cutoff) else 2.0 * np.pi * float(observer.cutoff)
        return sb.fd_lag(w_c, dt)
    if kind == "hgo":
        a1, a2 = np.asarray(observer.alpha1, dtype=float), np.asarray(observer.alpha2, dtype=float)
        return float(np.max(float(observer.eps) * a1 / a2))
    return 0.0


def _force_noise_accel(fig, M0, J, U) -> np.ndarray:
    """(n,) std of the joint accelerations [rad/s^2] the force reading's noise (after its low-pass) puts into a
    model term M0^-1 J^T F_m."""
    a = 0.0 if fig.force_lowpass is None else np.exp(-2.0 * np.pi * fig.force_lowpass * fig.dt)
    sf = np.sqrt(fig.force_noise ** 2 * (1.0 - a) / (1.0 + a) + fig.force_step_noise ** 2)
    G = np.linalg.solve(M0, J.T @ U)  # (n, s)
    return np.sqrt((G ** 2) @ (sf ** 2))


def _observer_and_crossover(g: AutoGains, fig, M0, J, env, tau_max, w_max: float, observer):
    """(w_o, FD cut-off [rad/s], w_L [rad/s]): the observer's bandwidth and the FD's cut-off under the encoder
    noise, and the loops' crossover bound under the delays and lags with that observer's lag."""
    accel = R_O * tau_max / np.diag(M0)  # the acceleration the observer is designed to miss, rho_o [rad/s^2]
    w_o = sb.observer_bandwidth_bound(fig, w_max, ZETA, accel, _force_noise_accel(fig, M0, J, env.U_s))
    cutoff = sb.fd_cutoff_bound(fig, w_max, accel)
    lag = observer_lag(observer, w_o, cutoff, fig.dt)
    w_L = sb.loop_crossover(fig, lag)
    g.crossover = w_L
    g.why["bounds"] = (f"sensors: delays {fig.encoder_delay}/{fig.force_delay}/{fig.actuator_delay} periods "
                       f"(encoder/force/actuator), observer lag {lag * 1e3:.3g} ms, crossover bound w_L = {w_L:.4g} "
                       f"rad/s; noise bounds w_o <= {w_o:.4g} rad/s, FD w_c <= {cutoff:.4g} rad/s")
    return w_o, cutoff, w_L


def _estimate_noise(fig, observer, w_o: float, cutoff: float) -> tuple[np.ndarray, np.ndarray]:
    """((n,) std of v^, (n,) std of its change per period) [rad/s] from the encoder noise."""
    kind, dt = _kind(observer), fig.dt
    if kind == "nno":
        gain = sb.nno_noise(w_o, dt, ZETA)
    elif kind == "fd":
        gain = sb.fd_noise(cutoff if _is_auto(observer.cutoff) else 2.0 * np.pi * float(observer.cutoff), dt)
    elif kind == "hgo":  # s^2 + (alpha1/eps) s + alpha2/eps^2: bandwidth sqrt(alpha2)/eps, damping a1/(2 sqrt(a2))
        a1, a2 = float(np.max(observer.alpha1)), float(np.min(observer.alpha2))
        gain = sb.nno_noise(np.sqrt(a2) / float(observer.eps), dt, a1 / (2.0 * np.sqrt(a2)))
    else:
        gain = (0.0, 0.0)
    return fig.encoder_noise * gain[0], fig.encoder_noise * gain[1]


def _sensor_loop_bounds(g: AutoGains, fig, M0, J, U, k, w_d, K_fp, K_pp, w_L, w_o, cutoff, observer):
    """(w_d, K_fp, K_pp) within the crossover w_L (w_d + K_fp, w_d + K_pp), the force mode's bound and the rate
    limit (the rms torque change per period that the estimate's and the force reading's noise ask, within
    RATE_SHARE rate_limit dt)."""
    K_fp = np.minimum(K_fp, max(w_L - w_d, 0.0))
    w_F = sb.force_mode_bound(fig)
    if np.isfinite(w_F) and w_d > w_F:  # w_d K_fp / (w_d + K_fp) <= w_F
        K_fp = np.minimum(K_fp, w_F * w_d / (w_d - w_F))
    K_pp = min(K_pp, max(w_L - w_d, 0.0))
    dv = _estimate_noise(fig, observer, w_o, cutoff)[1]
    dF = sb.lowpass_step_noise(fig)
    Jp = np.linalg.pinv(J)
    P = U @ U.T

    def torque_noise(lam: float) -> np.ndarray:
        D = M0 @ (lam * w_d * np.eye(len(M0)) + Jp @ (lam * U @ np.diag(K_fp) @ U.T + K_pp * (np.eye(len(P)) - P)) @ J)
        E = (lam * lam * w_d) * M0 @ Jp @ U @ np.diag(K_fp / k)
        return np.sqrt((D ** 2) @ (dv ** 2) + (E ** 2) @ (dF ** 2))

    lam = sb.rate_scale(fig, torque_noise)
    if lam < 1.0:
        g.why["bounds"] += f"; rate limit: loop gains x {lam:.3g}"
    g.why["bounds"] += f"; force mode <= {w_F:.4g} rad/s"
    return lam * w_d, lam * K_fp, K_pp


def _sensor_layers(g: AutoGains, fig, M0, J, U, k, w_d, K_fp, w_o, cutoff, observer) -> None:
    """The boundary layers widened past the noise of what they switch on: the controller's phi_c at least N_SIGMA
    times the noise of s^ and wide enough that the noise's crossing of it asks at most rate_limit dt per period;
    the observer's phi_o at least N_SIGMA times the encoder noise."""
    v, dv = _estimate_noise(fig, observer, w_o, cutoff)
    a = 0.0 if fig.force_lowpass is None else np.exp(-2.0 * np.pi * fig.force_lowpass * fig.dt)
    sf = np.sqrt(fig.force_noise ** 2 * (1.0 - a) / (1.0 + a) + fig.force_step_noise ** 2)
    R = np.linalg.pinv(J) @ U @ np.diag(K_fp / k)  # (n, s): dq_r per newton of force error [rad/s / N]
    s_noise = np.sqrt(v ** 2 + (R ** 2) @ (sf ** 2))
    ds_noise = np.sqrt(dv ** 2 + (R ** 2) @ (sb.lowpass_step_noise(fig) ** 2))
    phi_c = max(g["phi_c"], sb.N_SIGMA * float(np.max(s_noise)))
    if fig.rate_limited:
        phi_c = max(phi_c, float(np.max(sb.N_SIGMA * g["rho_c"] * ds_noise / (fig.rate_limit * fig.dt))))
    phi_o = max(g["phi_o"], sb.N_SIGMA * float(np.max(fig.encoder_noise)))
    if phi_c != g["phi_c"] or phi_o != g["phi_o"]:
        g.why["bounds"] += f"; boundary layers widened past the noise: phi_c {phi_c:.3g}, phi_o {phi_o:.3g}"
    g["phi_c"], g["phi_o"] = phi_c, phi_o


def _is_auto(x) -> bool:
    return isinstance(x, str) and x == "auto"


def _rbf_ranges(robot, q0: np.ndarray) -> tuple[list, list]:
    lo, hi = (np.asarray(x, dtype=float) for x in robot.position_limits())
    theta0 = robot.chart(q0)
    unbounded = ~(np.isfinite(lo) & np.isfinite(hi) & (hi > lo))  # e.g. a URDF's lower = upper = 0
    lo = np.where(unbounded, theta0 - np.pi, np.maximum(lo, theta0 - np.pi))
    hi = np.where(unbounded, theta0 + np.pi, np.minimum(hi, theta0 + np.pi))
    v = np.asarray(robot.model.velocityLimit, dtype=float)
    v = np.where((v > 0) & np.isfinite(v), v, 2.0)
    return [[float(a), float(b)] for a, b in zip(lo, hi)], [[float(-x), float(x)] for x in v]


def _fill_rbf(rbf: dict, robot, q0) -> dict:
    if not (_is_auto(rbf.get("q_ranges")) or _is_auto(rbf.get("v_range"))):
        return rbf
    if rbf.get("layout") == "diagonal":
        raise ConfigError("rbf.q_ranges: 'auto' ranges need layout ranges, random or grid, not diagonal")
    q_r, v_r = _rbf_ranges(robot, q0)
    out = dict(rbf)
    if _is_auto(rbf.get("q_ranges")):
        out["q_ranges"] = q_r
    if _is_auto(rbf.get("v_range")):
        out["v_range"] = v_r
    return out


def _fill(section, mapping: dict, g: AutoGains, robot, q0, phi: float, prefix: str):
    """The config section with its 'auto' values filled in, validated again."""
    data = section.model_dump()
    for field, key in mapping.items():
        if _is_auto(data.get(field)):
            data[field] = np.asarray(g[key], dtype=float).tolist()
    if isinstance(data.get("robust"), dict) and _is_auto(data["robust"].get("phi")):
        data["robust"] = {**data["robust"], "phi": phi}
    if isinstance(data.get("rbf"), dict):
        try:
            data["rbf"] = _fill_rbf(data["rbf"], robot, q0)
        except ConfigError as exc:
            raise ConfigError(f"{prefix}.{exc}") from None
    return type(section).model_validate(data)


def _any_auto(x) -> bool:
    if isinstance(x, dict):
        return any(_any_auto(v) for v in x.values())
    if isinstance(x, (list, tuple)):
        return any(_any_auto(v) for v in x)
    return _is_auto(x)


def has_auto(cfg) -> bool:
    """Whether any gain of the observer or the controller is written ``auto``."""
    return _any_auto(cfg.observer.model_dump()) or _any_auto(cfg.controller.model_dump())


def resolve_auto(cfg, nominal, kinematics, env, q0: np.ndarray):
    """``cfg`` with every ``auto`` gain replaced by its derived value (the config otherwise unchanged)."""
    if not has_auto(cfg):
        return cfg, None
    ag = cfg.auto_gains
    g = design_gains(nominal, kinematics, env, q0, float(cfg.simulation.dt),
                     c_d=C_D if ag.damping_bandwidth is None else float(ag.damping_bandwidth),
                     c_o=C_O if ag.observer_bandwidth is None else float(ag.observer_bandwidth),
                     sensors=cfg.sensors, observer=cfg.observer)
    obs = _fill(cfg.observer, {"K1": "K1", "K2": "K2", "rho": "rho_o", "cutoff": "cutoff"}, g, nominal, q0,
                g["phi_o"], "observer")
    ctrl = _fill(cfg.controller, {"K_d": "K_d", "K_fp": "K_fp", "K_pp": "K_pp", "K_np": "K_np", "rho": "rho_c"},
                 g, nominal, q0, g["phi_c"], "controller")
    left = [f"{name}.{k}" for name, sec in (("observer", obs), ("controller", ctrl))
            for k, v in sec.model_dump().items() if _is_auto(v)]
    if left:
        raise ConfigError(f"{left[0]}: 'auto' is not available for this field; give a number")
    return cfg.model_copy(update={"observer": obs, "controller": ctrl}), g
