"""``hpf-pin init``'s check: a scenario it writes passes its own bounds, or it says why none can.

Before writing, each candidate scenario is built and judged as the bench judges a run:

- the linearised loop is stable (:func:`hpf_pin.stability.check_stability`);
- a trial of the closed loop, :data:`T_TRIAL` seconds long, does not diverge, keeps the
  RMS force error at most 5 % of F_d and the RMS position error at most 1 mm over the
  settled window (t >= contact + 2 s), keeps max |tau_cmd| / limit at most 0.8 over the
  whole trial from t = 0, and reaches no joint's position limit.

T_TRIAL = 6 s is the 1 s force ramp plus one period of the 0.2 Hz circle: every point of
the path is visited with the full force on, and the settled window (from about 2.1 s)
holds about 4 s, three periods of the disturbance (5 rad/s). The rest of a 10 s run
repeats that path, but a candidate that passes its trial by a thin margin can still miss a
bound over the whole run; so a candidate that passes its trial is run once more for the
scenario's whole duration and judged on that run. The simulation is deterministic, so
the written scenario's `hpf-pin run` is that run: init never writes a scenario whose own
run misses the bounds.

A candidate that fails is adapted within a bounded search (at most :data:`MAX_TRIALS`
candidates, each one change from the best so far, kept only if it fails less), by what
failed first (:data:`REMEDIES`):

- instability or divergence: the networks' learning rates (the check runs with learning
  off, so a loop that learns too fast only shows in the trial), then a lower observer
  bandwidth, then a lower damping bandwidth;
- a torque above its bound: a smaller force target, then the learning rates, a smaller
  circle, the next q0; a torque far above it (a loop that rings) the learning rates first;
  a peak in the first 0.1 s, before the force ramp has risen, a smaller circle first (the
  circle's reference starts at its full speed);
- a joint limit reached: the next-best q0 of the q0 search, then a smaller circle;
- a position error: a smaller circle, a higher damping bandwidth, the next q0;
- a force error: a larger force target (while the torque leaves room: the error is
  mostly the nominal model's, so it shrinks relative to a larger F_d), the learning rates,
  a lower observer bandwidth, the next q0.

With a sensor profile (``init --sensors``) the check runs through its layer, and a force or a
position error tries a faster observer first (SENSOR_REMEDIES): where the delays bound the
loops, the observer's lag is part of the bound (hpf_pin.sensor_bounds.loop_crossover).

The search is deterministic: every candidate comes from the seeded generator.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from .autogains import C_D, C_O
from .errors import ConfigError, HpfPinWarning
from .init import InitResult, Variant, render_yaml, round_sig, scenario_for

__all__ = ["Trial", "SearchResult", "search_scenario", "evaluate", "joint_limit_excursions", "T_TRIAL",
           "MAX_TRIALS", "BOUNDS", "REMEDIES", "SENSOR_REMEDIES"]

T_TRIAL = 6.0  # [s] see the module doc
MAX_TRIALS = 8  # candidates tried at most
BOUNDS = {"force": 0.05, "position": 1e-3, "torque": 0.8}  # RMS force / F_d, RMS position [m], max |tau| / limit


def joint_limit_excursions(q: np.ndarray, robot) -> tuple[int, Optional[tuple]]:
    """(periods with some joint beyond its position limits, (joint, value, lower, upper) of the worst
    excursion or None) from a logged q (n columns, the chart) [rad or m]: the plant's own
    ``joint_limit_steps`` (hpf_pin.joint_limits), with where it went furthest."""
    from .joint_limits import bounds, limit_steps

    lim = bounds(robot)
    steps = limit_steps(q, lim) if len(q) else 0
    if not steps:
        return 0, None
    past = np.maximum(lim[0] - q, q - lim[1])  # > 0 beyond a limit
    k, j = np.unravel_index(int(np.argmax(past)), past.shape)
    return steps, (robot.joint_names[j], float(q[k, j]), float(lim[0, j]), float(lim[1, j]))


@dataclass
class Trial:
    """One candidate and its figures (None where a figure could not be measured)."""

    variant: Variant
    result: InitResult
    radius: float  # spectral radius in contact [-]
    stable: bool
    stability_note: str
    diverged: Optional[str]
    force: Optional[float]  # RMS force error / F_d over the settled window [-]
    position: Optional[float]  # RMS position error over the settled window [m]
    torque: float  # max |tau_cmd| / limit over the trial [-]
    torque_joint: str  # the joint of that maximum
    torque_time: float  # [s] when it was reached
    torque_limit: float  # that joint's limit [N m or N]
    limit_steps: int  # periods with a joint beyond its position limits
    limit: Optional[tuple]  # (joint, value, lower, upper) of the worst excursion
    seconds: float  # wall time of the check and the trial [s]
    static_gain: float = float("nan")  # the force loop's static gain over the surface stiffness [-]
    crossover: float = float("inf")  # the bound the sensors put on the loops' crossover w_d + K_fp [rad/s]
    summary: str = ""  # the stability check's one-line summary
    failed: dict = field(default_factory=dict)  # bound -> excess (figure / bound, or 1 + how far)
    full_run: bool = False  # measured over the scenario's whole duration (else over T_TRIAL)
    torque_unit: str = "N m"  # of torque_limit: "N" for a prismatic joint

    @property
    def passes(self) -> bool:
        return not self.failed

    def badness(self) -> tuple:
        """Orders candidates, best first: stable ones first, then by how many bounds and how far they fail."""
        return (not self.stable or self.diverged is not None, len(self.failed),
                float(sum(np.log(max(x, 1.0)) for x in self.failed.values())))


def _failures(t: Trial) -> dict:
    out = {}
    if not t.stable:
        out["stability"] = max(t.radius, 1.0 + 1e-6) if np.isfinite(t.radius) else np.inf
    if t.diverged is not None:
        out["divergence"] = np.inf
    for key, value in (("force", t.force), ("position", t.position)):
        if value is None:
            out[key] = np.inf  # the settled window held no contact
        elif value > BOUNDS[key]:
            out[key] = value / BOUNDS[key]
    if t.torque > BOUNDS["torque"]:
        out["torque"] = t.torque / BOUNDS["torque"]
    if t.limit_steps:
        _, x, lo, hi = t.limit
        out["joint_limit"] = 1.0 + max(lo - x, x - hi) / max(hi - lo, 1e-9)
    return out


def evaluate(result: InitResult, variant: Variant, full: bool = False) -> Trial:
    """Build ``result``'s scenario, check its stability and run it for T_TRIAL seconds (see the module doc),
    or, with ``full``, for its whole configured duration."""
    from .config import parse_config
    from .joint_limits import joint_units
    from .metrics import compute_metrics
    from .scenario import build_scenario
    from .stability import check_stability

    start = time.perf_counter()
    sim = build_scenario(parse_config(result.data, Path.cwd(), source=f"hpf-pin init {result.robot}"))
    rep = check_stability(sim, margin=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HpfPinWarning)
        res = sim.run(duration=sim.duration if full else min(T_TRIAL, sim.duration))
    m = compute_metrics(res)
    F_d = float(result.F_d)
    ratio = np.abs(res.arrays["tau_cmd"]) / res.effort_limit if res.steps else np.zeros((1, sim.plant.robot.n))
    k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    steps, worst = joint_limit_excursions(res.arrays["q"], sim.plant.robot)  # = m["joint_limit_steps"]
    gains = sim.auto_gains
    t = Trial(variant, result, rep.spectral_radius, rep.stable, rep.note, res.diverged,
              None if m["rms_force_error"] is None else m["rms_force_error"] / F_d, m["rms_position_error"],
              float(ratio[k, j]), sim.plant.robot.joint_names[j], float(k * sim.dt), float(res.effort_limit[j]),
              steps, worst, time.perf_counter() - start,
              float(np.min(gains.static_gain)) if gains is not None and len(gains.static_gain) else float("nan"),
              rep.summary())
    t.torque_unit = "N" if joint_units(sim.plant.robot)[j] == "m" else "N m"
    t.crossover = float(gains.crossover) if gains is not None else float("inf")
    t.failed = _failures(t)
    return t


# ------------------------------------------------------------------ the moves
@dataclass(frozen=True)
class _Move:
    """One kind of change, as a ladder of values of a Variant field (each step from the candidate's own)."""

    field: str
    ladder: tuple  # the values it takes, in turn
    text: Callable  # (old, new) -> what changed, in words
    up: bool = False  # the ladder climbs (else it descends)
    default: Optional[float] = None  # the value a None of the field stands for


def _bw(name: str, default: float):
    return lambda old, new: f"{name} w dt {default if old is None else old:g} -> {new:g}"


def _bandwidth(field_name: str, name: str, default: float, ladder: tuple, up: bool = False) -> _Move:
    return _Move(field_name, ladder, _bw(name, default), up, default)


MOVES = {
    "learning": _Move("learning_scale", (0.1, 0.01),
                      lambda old, new: f"the networks' learning rates (gamma) x {new:g} (were x {old:g})"),
    "observer": _bandwidth("observer_bandwidth", "observer bandwidth", C_O, (0.2, 0.12)),
    "damping": _bandwidth("damping_bandwidth", "damping bandwidth", C_D, (0.2, 0.12)),
    "damping_up": _bandwidth("damping_bandwidth", "damping bandwidth", C_D, (0.45, 0.6), up=True),
    "observer_up": _bandwidth("observer_bandwidth", "observer bandwidth", C_O, (0.45, 0.6), up=True),
    "force": _Move("force_scale", (0.5, 0.25, 0.125), lambda old, new: f"F_d x {new:g} (was x {old:g})"),
    "force_up": _Move("force_scale", (1.5, 2.0, 3.0), lambda old, new: f"F_d x {new:g} (was x {old:g})", up=True),
    "circle": _Move("radius", (0.01, 0.005), lambda old, new: f"circle radius {old * 100:g} cm -> {new * 100:g} cm"),
    "q0": _Move("q0_rank", (1, 2, 3), lambda old, new: f"q0: the q0 search's candidate {new + 1} (was {old + 1})",
                up=True),
}
# what to change, by the bound that failed, first things first; a torque far above its bound (BLOW_UP x the
# limit) is not the force target's (that asks at most half the limit at q0) but a loop that rings
REMEDIES = {
    "divergence": ("learning", "observer", "damping", "force"),
    "stability": ("learning", "observer", "damping"),
    "torque": ("force", "learning", "circle", "q0"),
    "torque_blow_up": ("learning", "observer", "damping", "force"),
    "torque_early": ("circle", "learning", "q0"),
    "joint_limit": ("q0", "circle"),
    "position": ("circle", "damping_up", "q0", "learning"),
    "force": ("force_up", "learning", "observer", "q0", "circle"),
}
# with a sensor profile whose delays bound the loops (hpf_pin.sensor_bounds.loop_crossover), the observer's lag
# is part of what bounds them: a faster observer (within its noise bound) lets the loops' crossover rise
SENSOR_REMEDIES = {**REMEDIES, "position": ("circle", "observer_up", "damping_up", "q0", "learning"),
                   "force": ("observer_up", "force_up", "learning", "observer", "q0", "circle")}
ORDER = ("divergence", "stability", "torque", "joint_limit", "position", "force")  # the bound fixed first
BLOW_UP = 2.0
EARLY = 0.1  # [s] a torque peak before this, with the force ramp (1 s) below a tenth of F_d, is not the force's


def _step(move: _Move, v: Variant) -> Optional[Variant]:
    """The variant one rung further down the move's ladder, or None at its end."""
    old = getattr(v, move.field)
    old = move.default if old is None else old
    later = [x for x in move.ladder if (x > old if move.up else x < old)]
    return replace(v, **{move.field: later[0]}) if later else None


# ------------------------------------------------------------------ words
def _n(x: float) -> str:
    return f"{round_sig(float(x), 3):g}"


def _pct(x: float) -> str:
    """A share as a percentage, with a third decimal where two would make it look like the bound."""
    text = f"{100 * x:.2f}"
    if text == f"{100 * BOUNDS['force']:.2f}" and x != BOUNDS["force"]:
        text = f"{100 * x:.3f}"
    return f"{text} %"


def failure_text(t: Trial, bound: str) -> str:
    """One failed bound of ``t`` in words and numbers."""
    F_d = t.result.F_d
    if bound == "stability":
        note = f"; {t.stability_note}" if t.stability_note else ""
        return f"the linearised loop is unstable (spectral radius {t.radius:.6g}{note})"
    if bound == "divergence":
        return f"the trial diverged ({t.diverged})"
    if bound == "force":
        if t.force is None:
            return "the tool did not press on the plane over the settled window"
        return f"RMS force error {_pct(t.force)} of F_d = {F_d:g} N (bound {_pct(BOUNDS['force'])})"
    if bound == "position":
        if t.position is None:
            return "the tool did not press on the plane over the settled window"
        return f"RMS position error {1e3 * t.position:.3g} mm (bound {1e3 * BOUNDS['position']:g} mm)"
    if bound == "torque":
        return (f"{t.torque_joint} asks {t.torque:.3g} x its {_n(t.torque_limit)} {t.torque_unit} limit at "
                f"t = {t.torque_time:.3f} s (bound {BOUNDS['torque']:g})")
    joint, x, lo, hi = t.limit
    return f"{joint} reaches {x:.4g} beyond its position limits [{lo:.4g}, {hi:.4g}] ({t.limit_steps} periods)"


def figures(t: Trial) -> str:
    """The candidate's figures on one line."""
    head = "stable" if t.stable else f"UNSTABLE (radius {t.radius:.6g})"
    if t.diverged is not None:
        return f"{head}, diverged"
    force = "no contact" if t.force is None else f"force error {_pct(t.force)}"
    pos = "" if t.position is None else f", position error {1e3 * t.position:.3g} mm"
    lim = f", {t.limit[0]} past its limits" if t.limit_steps else ""
    over = f" over the whole {t.result.data['simulation']['duration']:g} s run" if t.full_run else ""
    return f"{head}, {force}{pos}, max |tau|/limit {t.torque:.3g}{lim}{over}"


def _primary(t: Trial) -> str:
    return next(b for b in ORDER if b in t.failed)


def _reason(best: Trial, trials: list) -> str:
    """Why no candidate passes: the best one's first failed bound, with the physics behind it."""
    bound = _primary(best)
    text = failure_text(best, bound)
    if bound in ("force", "position") and np.isfinite(best.crossover):
        text += (f"; the sensors' delays and lags bound the loops' crossover w_d + K_fp to {best.crossover:.3g} rad/s "
                 "(docs/gains.md, gains for real sensors)")
    elif bound == "force" and np.isfinite(best.static_gain) and best.static_gain < 1.0:
        text += (f"; its force loop's static gain is only {best.static_gain:.2g} x the surface stiffness: the tool's "
                 "task-space inertia along the normal is too light for the plane at this control period")
    elif bound == "torque":
        r = best.result
        when = (f"t = {best.torque_time:.3f} s, in the start-up transient before the force has risen (F_d = "
                f"{r.F_d:g} N is reached at 1 s)" if best.torque_time < EARLY else
                f"t = {best.torque_time:.3f} s with F_d = {r.F_d:g} N (the arm holds {_n(r.F_hold)} N along the "
                "normal at q0)")
        u = best.torque_unit
        text = (f"{best.torque_joint} saturates: it asks {_n(best.torque * best.torque_limit)} {u} against its "
                f"{_n(best.torque_limit)} {u} limit ({best.torque:.3g} x, bound {BOUNDS['torque']:g}) at {when}")
    elif bound == "joint_limit":
        q0s = len({t.variant.q0_rank for t in trials})
        text += f", on each of the {q0s} q0 candidates tried"
    return text


# ------------------------------------------------------------------ the search
@dataclass
class SearchResult:
    """The best candidate, every candidate tried, and the lines that said what changed."""

    best: Trial
    trials: list
    changes: list
    seconds: float  # [s] wall time of the search

    @property
    def passes(self) -> bool:
        return self.best.passes

    def reason(self) -> str:
        """Why it failed, in one line (empty if it passes)."""
        return "" if self.passes else _reason(self.best, self.trials)

    def marked(self) -> InitResult:
        """The best candidate, its header saying what the search changed and, if it fails, by how much."""
        r, notes = self.best.result, self.best.result.notes
        extra = []
        if self.changes:
            extra += ["", f"init's check changed {len(self.changes)} thing(s) after its trial runs:"] + \
                     [f"  {c}" for c in self.changes]
        if not self.passes:
            extra += ["", "FAILS init's bounds (written with --force): " +
                      "; ".join(failure_text(self.best, b) for b in ORDER if b in self.best.failed)]
        if not extra:
            return r
        from .init import LINE_WIDTH, _wrap

        lines = list(notes["header"])
        for e in extra:
            lines += _wrap(e, LINE_WIDTH - 2, subsequent_indent="    " if e.startswith("  ") else "") or [""]
        return replace(r, yaml_text=render_yaml(r.data, lines, notes["comments"]))


def _kind(t: Trial, bound: str) -> str:
    """The REMEDIES key of a failed bound: a torque far above its bound, or early, is told apart."""
    if bound != "torque":
        return bound
    return "torque_blow_up" if t.torque > BLOW_UP else "torque_early" if t.torque_time < EARLY else "torque"


def _next_move(best: Trial, dead: set, fixed_force: bool, table: dict = REMEDIES) -> Optional[tuple]:
    """(move name, bound, variant) of the first remedy of ``table`` left for the first bound ``best`` fails that
    has not already failed to help with that bound (``dead`` holds those (bound, move) pairs), else None."""
    for bound in ORDER:
        if bound not in best.failed:
            continue
        remedies = table[_kind(best, bound)]
        for name in remedies:
            if (bound, name) in dead or (name.startswith("force") and fixed_force):
                continue
            cand = _step(MOVES[name], best.variant)
            if cand is None:
                continue
            if name == "force_up" and best.torque * cand.force_scale / best.variant.force_scale > BOUNDS["torque"]:
                continue  # no room to press harder
            return name, bound, cand
    return None


def _candidate(robot: str, ee, target_force, variant: Variant, sensors: Optional[str] = None) -> Trial:
    """The candidate's trial; one that passes it is run again for its whole duration, which is what it is
    judged on then: the written scenario's own run is that run (the simulation is deterministic)."""
    result = scenario_for(robot, ee=ee, target_force=target_force, variant=variant, sensors=sensors)
    t = evaluate(result, variant)
    if t.passes and float(result.data["simulation"]["duration"]) > T_TRIAL:
        t = evaluate(result, variant, full=True)
        t.full_run = True
    return t


def search_scenario(robot: str, ee: Optional[str] = None, target_force: Optional[float] = None,
                    say: Callable[[str], None] = print, max_trials: int = MAX_TRIALS,
                    sensors: Optional[str] = None) -> SearchResult:
    """init's first candidate, checked; adapted by what failed (see the module doc) until one passes or
    ``max_trials`` candidates were tried. ``say`` gets one line per change. ``sensors`` names a sensor profile
    (hpf_pin.init_sensors); its candidates are adapted by SENSOR_REMEDIES."""
    start = time.perf_counter()
    best = _candidate(robot, ee, target_force, Variant(), sensors)
    trials, changes, dead = [best], [], set()
    table = REMEDIES if sensors is None else SENSOR_REMEDIES
    while not best.passes and len(trials) < max_trials:
        pick = _next_move(best, dead, target_force is not None, table)
        if pick is None:
            break
        name, bound, variant = pick
        try:
            t = _candidate(robot, ee, target_force, variant, sensors)
        except (LookupError, ConfigError):  # no further q0 candidate; a --target-force it cannot hold there
            dead.add((bound, name))
            continue
        trials.append(t)
        move = MOVES[name]
        what = move.text(getattr(best.variant, move.field), getattr(variant, move.field))
        better = t.badness() < best.badness()
        line = f"{failure_text(best, bound)}: {what}: {figures(t)}" + ("" if better else " (no better: undone)")
        say(f"init: {line}")
        if better:
            changes.append(f"{what} ({failure_text(best, bound)})")
            best = t
        else:
            dead.add((bound, name))
    return SearchResult(best, trials, changes, time.perf_counter() - start)
