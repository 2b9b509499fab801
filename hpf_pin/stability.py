"""Closed-loop stability check: the spectral radius of the linearised one-period map.

The whole discrete loop of one control period (plant integration, measurement,
observer, model terms, controller) maps the state z_k to z_k+1, with

    z = (q, v) of the plant and the observer's state (e.g. the NNO's x^1, x^2)

(plus any controller state, such as an integrator), and, with a ``sensors:`` section, the
values the sensor layer carries from one period to the next: the delay lines of the
encoders, the force sensor and the actuator (each value waiting in them), the force
sensor's low-pass state, the actuator's lag state and its rate limiter's previous output
(inert while the limiter is not saturated, as at an equilibrium), and the measurement
(q_m, F_m) the observer has seen, held for the next period's controller. The period goes
through the layer as a run's does (``Simulation.sense``, ``ControllerRuntime.control``,
``Simulation.actuate``), with noise, drift and quantisation off (``SensorLayer.deterministic``); bias, saturation,
ripple, filters and delays stay. Without the section the map and its numbers are those of
the plant, observer and controller alone. The map is linearised numerically
by central differences in tangent coordinates (``pin.integrate`` / ``pin.difference``
for configurations), so that coupled modes across joints, the observer-controller
interaction and the discretisation are all seen. Its spectral radius below 1 means
that small deviations decay from one period to the next.

What is held fixed for the linearisation:

- the network weights are frozen at zero (learning rates set to 0);
- the robust terms (sgn or boundary layer) are bounded inputs, left out by setting
  their gains to zero; so is Coulomb friction;
- the references are constant: X_d held at X_d(0), F_d at its final value F_d(t_end)
  (zero in free space), every derivative zero; the disturbance tau_d is off.

Two operating points:

- **in contact**: the loop, as configured, runs with those references until it settles;
  then, frozen as above, Newton's method finds its equilibrium nearby, and it is
  linearised there (a rate-limited drive that does not settle after the references' step
  settles again with the force rising to its held value along a ramp over the first half
  of the run: the step asks the drive for a jump it can only slew through);
- **free space** at q0 (contact switched off): the mode along an unconstrained force
  direction is neutral (|lambda| = 1), since nothing feeds back the position along it.
  Those s eigenvalues are reported apart and do not count as unstable.

"Stable" means a radius below 1 in contact and no free-space mode above 1 other than
the neutral ones. In free space the actuator starts at rest at its command at q0 (not
from zero torque, which a rate limiter would hold saturated).

**Delay margin** (``delay_margin_periods``): the largest d such that the loop stays
stable, in contact and in free space, with every extra actuator delay of 0 to d periods
added to the layer's own (to an ideal layer, through exact channels), searched up to
MAX_DELAY_MARGIN = 20 and reported as 20 when it is at least that; -1 when the loop is
unstable without extra delay, so that margin + 1 is always the smallest extra delay found
unstable. A pure delay does not move the equilibrium: the same point is used, the delay
line lengthened and filled with the command there.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Optional

import numpy as np
import pinocchio as pin

from .sensors.layer import SensorLayer
from .simulation import References, Simulation
from .trajectories import Constant, Ramp, VectorTrajectory

__all__ = ["MAX_DELAY_MARGIN", "StabilityReport", "check_stability", "delay_margin", "linearise", "longer_delay",
           "margin_text", "radius_text"]

_NEUTRAL_TOL = 2e-3  # |lambda - 1| below which a free-space force-direction mode is neutral
MAX_DELAY_MARGIN = 20  # [periods] the delay margin's search stops here


@dataclass
class StabilityReport:
    """Spectral radii of the linearised one-period map (see the module doc)."""

    spectral_radius: float  # max |lambda| in contact [-]
    stable: bool
    dominant_joints: list[str]  # joints that carry the dominant in-contact mode
    free_space_radius: float  # max |lambda| in free space, neutral modes excluded [-]
    neutral: list[float] = field(default_factory=list)  # |lambda| of the neutral free-space modes
    settled: bool = True  # the in-contact settling run reached an equilibrium
    settle_time: float = 0.0  # [s] simulated before the equilibrium search
    contact_force: Optional[list[float]] = None  # F [N] at the in-contact point
    note: str = ""
    delay_margin_periods: Optional[int] = None  # extra actuator delay kept stable [periods]; -1: unstable at 0

    def as_dict(self) -> dict:
        return {"spectral_radius": self.spectral_radius, "stable": self.stable,
                "dominant_joints": self.dominant_joints, "free_space_radius": self.free_space_radius,
                "neutral_modes": self.neutral, "settled": self.settled, "settle_time": self.settle_time,
                "contact_force": self.contact_force, "note": self.note,
                "delay_margin_periods": self.delay_margin_periods}

    def summary(self) -> str:
        verdict = "stable" if self.stable else "UNSTABLE"
        s = (f"closed-loop spectral radius {radius_text(self.spectral_radius)} in contact, "
             f"{radius_text(self.free_space_radius)} in free space: {verdict}")
        if self.dominant_joints:
            s += f"; dominant mode on {', '.join(self.dominant_joints)}"
        if self.delay_margin_periods is not None and self.delay_margin_periods >= 0:
            s += f"; delay margin {margin_text(self.delay_margin_periods)}"
        if self.note:
            s += f" ({self.note})"
        return s


class _NoContact:
    """A stand-in environment for the plant in free space: no force."""

    def __init__(self, m: int):
        self.m, self.D_e = m, None
        self._zero = np.zeros(m)

    def wrench(self, X, dX=None):
        return self._zero


def _freeze(obj) -> None:
    for name in tuple(obj.robust_fields) + tuple(obj.learning_fields):
        value = getattr(obj, name)
        setattr(obj, name, np.zeros_like(value) if isinstance(value, np.ndarray) else 0.0)


def _constant_refs(sim: Simulation, F_d: np.ndarray) -> References:
    X_d = sim.refs.position.value(0.0)
    x_d = sim.refs.posture.value(0.0)
    const = lambda a: VectorTrajectory([Constant(float(x)) for x in a])  # noqa: E731
    return References(force=const(F_d), position=const(X_d), posture=const(x_d))


class _Loop:
    """A copy of a Simulation's components, frozen for linearisation, and its period map.

    With a sensor layer the copy's layer is :meth:`SensorLayer.deterministic` and the state adds the values the
    layer carries between periods (:meth:`SensorLayer.carried_state`) and the measurement (q_m, F_m) the observer
    has seen, held for the controller of the next period.
    """

    def __init__(self, sim: Simulation, contact: bool):
        self.sim = copy.deepcopy(sim)
        s = self.sim
        s.sensors = s.sensors.deterministic()  # noise, drift and quantisation off
        s.reset()
        s.plant.disturbance = None
        s.plant.coulomb = np.zeros(s.plant.robot.n)  # a bounded input, left out
        if not contact:
            s.plant.env = _NoContact(s.env.m)
        F_end = s.refs.force.value(s.duration) if contact else np.zeros(s.env.s)
        self.refs = _constant_refs(s, F_end)
        self.ref = self.refs(0.0)
        self.model = s.plant.robot.model
        self.with_dJ = bool(getattr(s.controller, "needs_jdot", True))
        self.limit = ((lambda t, tau, *_: np.clip(tau, -s.effort_limit, s.effort_limit)) if s.clip_torque else None)
        self.sensed = not s.sensors.ideal
        self.command = None  # the last period's command to the drive (after the clip) [N m]
        q, F_e = s.plant.measure()
        if self.sensed:
            _, _, self.q_m, self.F_m = s.sense(0, q, F_e)  # period 0: the layer starts from this reading
            s.observer.update(self.q_m)
        else:
            s.observer.update(q)  # the state is taken after the observer has seen q_k
        self.enumerate()

    def enumerate(self) -> None:
        """The state's fields (owner, attribute, kind "q" or "v"), the plant's (q, v) first, and their sizes."""
        s = self.sim
        fields = [(s.plant, "q", "q"), (s.plant, "v", "v")]
        fields += [(s.observer, a, k) for a, k in s.observer.state_fields]
        fields += [(s.controller, a, k) for a, k in s.controller.state_fields]
        if self.sensed:
            fields += [(o, a, "v") for o, a in s.sensors.carried_state()]
            fields += [(self, "q_m", "q"), (self, "F_m", "v")]
        n = s.plant.robot.n
        self.fields = fields
        self.sizes = [n if k == "q" else np.size(getattr(o, a)) for o, a, k in fields]

    def add_actuator_delay(self, extra: int) -> None:
        """``extra`` more periods of actuator delay (through exact channels when the layer is ideal), the new
        slots holding the command of the current state: at an equilibrium the equilibrium stays one."""
        s, z = self.sim, self.get()
        self.step_map(z)
        u = self.command
        self.set(z)
        if not self.sensed:  # the ideal measurement is the plant's own at this state
            s.sensors = SensorLayer.exact(s.plant.robot.n, s.env.m, s.dt)
            self.q_m, self.F_m = s.plant.measure()
            self.sensed = True
        s.sensors.actuator.add_delay(extra, u)
        self.enumerate()

    def rest_drive(self) -> None:
        """Put the actuator (delay line, lag, rate limiter) at rest at the command of the current state, as if it
        had been applying it for long (no-op without one)."""
        act = self.sim.sensors.actuator
        if act is None:
            return
        z = self.get()
        self.step_map(z)
        u = self.command
        self.set(z)
        act.reset(u)

    def freeze(self) -> None:
        """Weights back to zero, robust gains and learning rates to zero; the state is kept."""
        state = self.get()
        self.sim.observer.reset()
        self.sim.controller.reset()
        _freeze(self.sim.observer)
        _freeze(self.sim.controller)
        self.set(state)

    # ----------------------------------------------------------- state access
    def get(self) -> list[np.ndarray]:
        return [np.array(getattr(o, a), dtype=float, copy=True) for o, a, _ in self.fields]

    def set(self, state: list[np.ndarray]) -> None:
        for (o, a, _), x in zip(self.fields, state):
            setattr(o, a, np.array(x, dtype=float, copy=True))
        self.sim.plant.forget_measurement()
        self.sim.observer.clear_pending()

    def plus(self, state, dz: np.ndarray) -> list[np.ndarray]:
        out, i = [], 0
        for (_, _, kind), x, size in zip(self.fields, state, self.sizes):
            d = dz[i:i + size]
            out.append(pin.integrate(self.model, x, d) if kind == "q" else x + d.reshape(np.shape(x)))
            i += size
        return out

    def minus(self, a, b) -> np.ndarray:
        """a - b in tangent coordinates."""
        parts = [pin.difference(self.model, y, x) if kind == "q" else np.ravel(x - y)
                 for (_, _, kind), x, y in zip(self.fields, a, b)]
        return np.concatenate(parts)

    # ------------------------------------------------------------ the period
    def period(self) -> None:
        """One control period from the state after the observer's update, by the loop's own steps."""
        s = self.sim
        plant, obs = s.plant, s.observer
        if self.sensed:
            self._sensed_period()
            return
        q, F_e = plant.measure()
        q_hat, v_hat = obs.estimate(q)
        p = s.control(0, 0.0, q, F_e, q_hat, v_hat, self.ref, self.limit)
        obs.predict(q, p.tau, p.tau_e, p.terms)
        plant.step(p.tau, s.dt)
        self.command = p.tau
        q1, _ = plant.measure()
        obs.update(q1)

    def _sensed_period(self) -> None:
        """The period of :meth:`Simulation.sensed_period`, from the held measurement to the next one."""
        s = self.sim
        plant, robot = s.plant, s.plant.robot
        q_hat, v_hat = s.observer.estimate(self.q_m)
        theta = plant.q.copy() if robot.nq == robot.n else robot.chart(plant.q)
        c = s.runtime.control(0.0, self.q_m, self.F_m, q_hat, v_hat, self.ref, self.limit)
        s.actuate(c.tau, c.terms.G, theta)  # the plant steps under the actuator's torque
        s.observer.predict(self.q_m, c.tau, c.tau_e, c.terms)  # the (limited) command, never the applied tau
        self.command = s.sensors.drive_command(c.tau, c.terms.G)
        q1, F1 = plant.measure()
        _, _, self.q_m, self.F_m = s.sense(1, q1, F1)  # k > 0: the layer carries on from its state
        s.observer.update(self.q_m)

    def step_map(self, state) -> list[np.ndarray]:
        self.set(state)
        self.period()
        return self.get()

    def rate_limited(self) -> bool:
        """Whether the layer's drive has a torque rate limit."""
        act = self.sim.sensors.actuator
        return act is not None and bool(np.isfinite(act.rate_limit).any())

    def _ramped_refs(self, t_max: float) -> References:
        """The held references with the force rising from the scenario's F_d(0) to its held value along a ramp
        over the first half of a settling run of t_max [s]."""
        F0, F1 = self.sim.refs.force.value(0.0), self.refs.force.value(0.0)
        ramp = VectorTrajectory([Ramp(float(a), float(b), 0.0, 0.5 * t_max) for a, b in zip(F0, F1)])
        return References(force=ramp, position=self.refs.position, posture=self.refs.posture)

    def settle(self, t_max: float, ramp: bool = False) -> tuple[bool, float]:
        """Run the loop for up to t_max [s] (``ramp``: the force reference along :meth:`_ramped_refs`); False (and
        the last finite state) if it diverges."""
        s = self.sim
        steps = int(round(t_max / s.dt))
        window = max(1, int(round(0.05 / s.dt)))
        last_good = self.get()
        held = self.ref
        try:
            return self._settle(steps, window, last_good, self._ramped_refs(t_max) if ramp else None)
        finally:
            self.ref = held

    def _settle(self, steps: int, window: int, last_good: list, refs: Optional[References]) -> tuple[bool, float]:
        s = self.sim
        for k in range(steps):
            if refs is not None:
                self.ref = refs(k * s.dt)
            try:
                self.period()
            except (np.linalg.LinAlgError, FloatingPointError):
                self.set(last_good)
                return False, k * s.dt
            if not np.abs(s.plant.v).max() <= s.max_velocity:  # also catches NaN
                self.set(last_good)  # linearise where it was still finite
                return False, k * s.dt
            if k % window == 0:
                last_good = self.get()
        return True, steps * s.dt

    def equilibrium(self, iterations: int = 20, tol: float = 1e-10) -> bool:
        """Newton's method on Phi(z) = z from the current state; True if it converged."""
        for _ in range(iterations):
            z = self.get()
            try:
                r = self.minus(self.step_map(z), z)
            except (np.linalg.LinAlgError, FloatingPointError):
                self.set(z)
                return False
            if not np.all(np.isfinite(r)):
                self.set(z)
                return False
            if np.abs(r).max() < tol:
                self.set(z)
                return True
            A = linearise(self)
            if not np.all(np.isfinite(A)):
                return False
            try:
                dz = -np.linalg.solve(A - np.eye(len(r)), r)
            except np.linalg.LinAlgError:
                return False
            self.set(self.plus(z, dz))
        return False


def linearise(loop: _Loop, eps: float = 1e-7) -> np.ndarray:
    """The Jacobian of the one-period map at the loop's current state (central differences); NaN where a
    period fails on non-finite numbers (a state or a gain that overflows)."""
    z0 = loop.get()
    dim = sum(loop.sizes)
    A = np.full((dim, dim), np.nan)
    try:
        base = loop.step_map(z0)
        for i in range(dim):
            e = np.zeros(dim)
            e[i] = eps
            zp = loop.step_map(loop.plus(z0, e))
            zm = loop.step_map(loop.plus(z0, -e))
            A[:, i] = (loop.minus(zp, base) - loop.minus(zm, base)) / (2 * eps)
    except (np.linalg.LinAlgError, FloatingPointError):
        A[:] = np.nan
    loop.set(z0)
    return A


def margin_text(d: int) -> str:
    """A delay margin as the reports write it: "3 periods of extra actuator delay", "at least 20 ...", and
    "-1 (unstable without extra actuator delay)"."""
    if d < 0:
        return f"{d} (unstable without extra actuator delay)"
    return ("at least " if d >= MAX_DELAY_MARGIN else "") + f"{d} period{'' if d == 1 else 's'} of extra actuator delay"


def radius_text(x: float) -> str:
    """A spectral radius as the reports write it (6 decimals; a huge one in exponent form)."""
    return f"{x:.6f}" if x < 1e6 else f"{x:.3g}"


def _dominant_joints(loop: _Loop, vec: np.ndarray, names: list[str], share: float = 0.2) -> list[str]:
    n = len(names)
    w = np.abs(vec[:n]) ** 2 + np.abs(vec[n:2 * n]) ** 2  # plant q and v parts
    for size, start in zip(loop.sizes[2:], np.cumsum(loop.sizes)[1:-1]):
        if size == n:  # observer (or controller) state per joint
            w = w + np.abs(vec[start:start + n]) ** 2
    if w.sum() == 0:
        return []
    w = w / w.sum()
    order = np.argsort(-w)
    return [names[i] for i in order if w[i] >= share] or [names[order[0]]]


def _free_space(loop: _Loop, sim: Simulation, A: Optional[np.ndarray] = None) -> tuple[float, list[float]]:
    """(radius without the neutral modes, |lambda| of the neutral modes) of a free-space loop at its state
    (of the map ``A`` if given, else of the loop's linearisation)."""
    A = linearise(loop) if A is None else A
    if not np.all(np.isfinite(A)):
        return np.inf, []
    lam, V = np.linalg.eig(A)
    n = sim.plant.robot.n
    q0 = loop.get()[0]
    J = sim.kinematics.jacobian(q0)
    U = sim.env.U_s  # (m, s) force directions
    neutral_idx = []
    for i in np.argsort(np.abs(np.abs(lam) - 1.0)):
        if len(neutral_idx) == sim.env.s or abs(abs(lam[i]) - 1.0) > _NEUTRAL_TOL:
            break
        dX = J @ np.real(V[:n, i])
        if np.linalg.norm(dX) > 0 and np.linalg.norm(U.T @ dX) >= 0.7 * np.linalg.norm(dX):
            neutral_idx.append(i)
    rest = np.delete(np.abs(lam), neutral_idx)
    return (float(rest.max()) if rest.size else 0.0), [float(abs(lam[i])) for i in neutral_idx]


def _free_loop(sim: Simulation) -> _Loop:
    """The frozen loop at q0 in free space, its drive at rest at its command there."""
    loop = _Loop(sim, contact=False)
    loop.freeze()
    loop.rest_drive()
    return loop


def _contact_radius(loop: _Loop, A: Optional[np.ndarray] = None) -> tuple[float, np.ndarray]:
    """(max |lambda|, its eigenvector) of the loop at its state (of the map ``A`` if given); inf when the map is
    not finite."""
    A = linearise(loop) if A is None else A
    lam, V = np.linalg.eig(A) if np.all(np.isfinite(A)) else (np.array([np.inf]), np.ones((len(A), 1)))
    i = int(np.argmax(np.abs(lam)))
    return float(np.abs(lam[i])), V[:, i]


def _radius(A: np.ndarray) -> float:
    """max |lambda| of A; inf when A is not finite."""
    return float(np.abs(np.linalg.eigvals(A)).max()) if np.all(np.isfinite(A)) else np.inf


def longer_delay(loop: _Loop, A: np.ndarray, extra: int) -> np.ndarray:
    """The map ``A`` of ``loop`` (whose actuator delay line holds L >= 1 commands) with ``extra`` more periods of
    actuator delay.

    A delay line is a shift register: each period its values move one place, the first (next out) drives the
    actuator and the command enters last; nothing else reads them. So the loop's blocks are those of the first
    row's columns and of the last row's rows, and the map for L + extra rows is assembled from them exactly
    (what linearising the longer line numerically gives, up to rounding; a test checks it).
    """
    line = loop.sim.sensors.actuator.delay_line
    i = next(k for k, (owner, _, _) in enumerate(loop.fields) if owner is line)
    o, L = int(sum(loop.sizes[:i])), line.periods
    n = loop.sizes[i] // L
    dim = len(A)
    L2, N = L + extra, dim + extra * n
    rest_old = np.r_[0:o, o + L * n:dim]
    rest_new = np.r_[0:o, o + L2 * n:N]
    first = np.arange(o, o + n)  # the next out, at the same place in both
    last_old, last_new = first + (L - 1) * n, first + (L2 - 1) * n
    B = np.zeros((N, N))
    B[np.ix_(rest_new, rest_new)] = A[np.ix_(rest_old, rest_old)]
    B[np.ix_(rest_new, first)] = A[np.ix_(rest_old, first)]
    B[np.ix_(last_new, rest_new)] = A[np.ix_(last_old, rest_old)]  # the command
    B[np.ix_(last_new, first)] = A[np.ix_(last_old, first)]
    for r in range(L2 - 1):  # row r takes row r + 1's value
        B[o + r * n:o + (r + 1) * n, o + (r + 1) * n:o + (r + 2) * n] = np.eye(n)
    return B


def delay_margin(contact: _Loop, free: _Loop, sim: Simulation, most: int = MAX_DELAY_MARGIN) -> int:
    """The largest d <= ``most`` such that the loop is stable in contact and in free space with every extra
    actuator delay of 0 to d periods, given that it is stable with none (``most`` when it is at ``most``).

    Each loop gets one more period of actuator delay in place, its new slot holding the command at the loop's
    point (a pure delay does not move an equilibrium), and is linearised again; the longer delays' maps follow
    from that one (:func:`longer_delay`). The search stops at the first unstable d.
    """
    contact.add_actuator_delay(1)
    free.add_actuator_delay(1)
    A_c, A_f = linearise(contact), linearise(free)
    for d in range(1, most + 1):
        if not _radius(longer_delay(contact, A_c, d - 1)) < 1.0:
            return d - 1
        if not _free_space(free, sim, longer_delay(free, A_f, d - 1))[0] < 1.0:
            return d - 1
    return most


def _settled(sim: Simulation, t_settle: float) -> tuple[_Loop, bool, float, bool]:
    """(the frozen in-contact loop, whether its settling run stayed finite, its length [s], whether an equilibrium
    was found). A rate-limited drive that does not settle after the step of the held references settles again
    with the force along a ramp (:meth:`_Loop.settle`): the step asks it for a jump it can only slew through."""
    loop = _Loop(sim, contact=True)
    finite, t_used = loop.settle(t_settle)
    loop.freeze()
    settled = finite and loop.equilibrium()
    if not settled and loop.rate_limited():
        loop = _Loop(sim, contact=True)
        finite, t_used = loop.settle(t_settle, ramp=True)
        loop.freeze()
        settled = finite and loop.equilibrium()
    return loop, finite, t_used, settled


def check_stability(sim: Simulation, t_settle: float = 2.0, margin: bool = True) -> StabilityReport:
    """Linearise ``sim``'s closed loop in contact and in free space (see the module doc).

    The in-contact point: the loop (with its robust terms and learning) runs t_settle [s]
    with the held references; then, frozen, Newton's method on the period map finds the
    equilibrium nearby. With ``margin`` the report's ``delay_margin_periods`` is searched
    (:func:`delay_margin`; -1 when the loop is unstable without extra delay); else it is None.
    """
    loop, finite, t_used, settled = _settled(sim, t_settle)
    note = "" if settled else ("the loop diverged while settling" if not finite
                               else "no equilibrium found near where the loop settled")
    radius, vec = _contact_radius(loop)
    joints = _dominant_joints(loop, vec, sim.plant.robot.joint_names) if np.isfinite(radius) else []
    q, F_e = loop.sim.plant.measure()
    F = loop.sim.env.force(F_e)
    free_loop = _free_loop(sim)
    free, neutral = _free_space(free_loop, sim)
    stable = bool(radius < 1.0 and free < 1.0 and settled)
    if not settled and radius < 1.0:
        note += "; counted as unstable"
    dm = None if not margin else (delay_margin(loop, free_loop, sim) if stable else -1)
    return StabilityReport(radius, stable, joints, free, neutral, settled, t_used,
                           [float(x) for x in F], note, dm)
