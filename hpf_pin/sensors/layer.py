"""The measurement and actuation layer between the plant and the controller.

    plant --q, F_e--> encoders, force sensor --q_m, F_m--> observer, controller --tau_cmd--> actuator --tau--> plant

Built from the config's ``sensors`` section (:meth:`SensorLayer.from_config`); without one, or with one
whose every channel is exact, the layer is ``ideal`` and the loop does not call it at all (the measurement
is the true state, the command is applied as it is). Each channel (``joint_position``, ``force``,
``actuator``) draws from its own random stream, derived from ``sensors.seed`` and the channel's name
(:func:`~hpf_pin.sensors.noise.channel_rngs`), so a run is reproducible bit for bit and adding a channel
leaves the others' numbers alone.

The observer and the controller see only q_m, F_m and their own command (the observer's model term takes the
command, never the applied torque). The oracle observer is the one exception, by design: it reads the plant's
true velocity (``ObserverContext.true_velocity``), whatever the encoders say.

Joint values are in the chart (one per DOF, a continuous joint's angle) [rad or m].
"""

from __future__ import annotations

import math
from typing import Optional

import numpy as np

from ..arrays import as_vector
from ..errors import ConfigError
from .actuator import Actuator
from .encoder import Encoder
from .force import ForceSensor
from .noise import channel_rngs

__all__ = ["SensorLayer", "CHANNELS"]

CHANNELS = ("joint_position", "force", "actuator")  # the random streams' names


def encoder_steps(jp, robot) -> np.ndarray:
    """The quantisation step per DOF (n,) [rad or m] of ``sensors.joint_position``; 0 where exact.

    ``counts_per_rev`` sets 2 pi / counts on revolute and continuous joints; a prismatic joint then takes
    ``prismatic_step`` [m] (exact without it). ``step`` [rad or m] is the step itself, per joint.
    """
    from ..joint_limits import joint_units

    n = robot.n
    prismatic = np.array([u == "m" for u in joint_units(robot)])
    cpr, step = jp.counts_per_rev, jp.step
    if cpr is not None and step is not None:
        raise ConfigError("sensors.joint_position: give counts_per_rev or step, not both")
    if step is not None:
        out = as_vector(step, n, "sensors.joint_position.step")
    elif cpr is not None:
        counts = as_vector(cpr, n, "sensors.joint_position.counts_per_rev")
        pstep = as_vector(jp.prismatic_step or 0.0, n, "sensors.joint_position.prismatic_step")
        out = np.where(prismatic, pstep, 2.0 * math.pi / np.where(counts > 0, counts, np.inf))
    else:
        out = np.zeros(n)
    if np.any(~np.isfinite(out)) or np.any(out < 0):
        raise ConfigError(f"sensors.joint_position: steps {out.tolist()}: expected finite values >= 0 [rad or m]")
    return out


class SensorLayer:
    """Encoders, contact force sensor and actuator of one arm; ``ideal`` when built from no config."""

    def __init__(self, encoder: Optional[Encoder] = None, force: Optional[ForceSensor] = None,
                 actuator: Optional[Actuator] = None, needs_jacobian: bool = False):
        self.encoder, self.force, self.actuator = encoder, force, actuator
        self.ideal = encoder is None and force is None and actuator is None
        self.needs_jacobian = needs_jacobian  # the force is estimated from joint torques through J^T

    @classmethod
    def from_config(cls, cfg, robot, m: int, s: int, dt: float) -> "SensorLayer":
        """The layer of ``cfg`` (a :class:`~hpf_pin.config.SensorsConfig`, or None: ideal) for ``robot`` (n joints),
        m task and s force dimensions, at the control period dt [s]. Channel errors name ``sensors.<field>``.

        A section whose every channel is exact (``ideal.yaml``, or fields that change nothing) gives the ideal
        layer too: the loop then takes its exact path, bit for bit the run without a section."""
        if cfg is None:
            return cls()
        n = robot.n
        rngs = channel_rngs(int(cfg.seed), list(CHANNELS))
        jp, fc, ac = cfg.joint_position, cfg.force, cfg.actuator
        try:
            encoder = Encoder(encoder_steps(jp, robot), jp.noise_std, jp.bias, int(jp.delay), rngs["joint_position"],
                              n=n)
            force = ForceSensor(fc.noise_std, fc.bias, fc.drift, fc.resolution, fc.saturation, fc.lowpass,
                                int(fc.delay), dt, rngs["force"], fc.source,
                                as_vector(fc.torque_noise_std, n, "force.torque_noise_std"), m=m)
            actuator = Actuator(int(ac.delay), ac.bandwidth, ac.resolution, ac.rate_limit, ac.ripple,
                                int(ac.ripple_per_rev), dt, n=n, adds_gravity=bool(ac.adds_gravity))
        except ConfigError as exc:
            raise ConfigError(f"sensors.{exc}") from None
        if encoder.exact and force.exact and actuator.exact:
            return cls()
        return cls(encoder, force, actuator, needs_jacobian=force.needs_jacobian)

    @classmethod
    def exact(cls, n: int, m: int, dt: float) -> "SensorLayer":
        """Channels that change nothing (no bias, noise, filter or delay) for n joints and m force components at
        the period dt [s]: the ideal layer's measurement, through the layer (so a delay can be added to it)."""
        return cls(Encoder(0.0, 0.0, 0.0, 0, None, n=n),
                   ForceSensor(0.0, 0.0, 0.0, 0.0, None, None, 0, float(dt), None, m=m),
                   Actuator(0, None, 0.0, None, 0.0, dt=float(dt), n=n))

    def deterministic(self) -> "SensorLayer":
        """A fresh copy without noise, drift and quantisation (bias, saturation, ripple, filters, lags, the rate
        limit and delays kept): the layer the stability check linearises. The ideal layer is its own."""
        if self.ideal:
            return self
        return SensorLayer(self.encoder.deterministic(), self.force.deterministic(), self.actuator.deterministic())

    def carried_state(self) -> list[tuple[object, str]]:
        """(owner, attribute) of each value the channels carry from one period to the next (delay lines, filter
        and lag states, the rate limiter's memory), each an array; none for the ideal layer."""
        if self.ideal:
            return []
        return self.encoder.carried_state() + self.force.carried_state() + self.actuator.carried_state()

    def reset(self, theta0: np.ndarray, F0: np.ndarray) -> None:
        """Back to the start: every delay line holds the initial reading of theta0 [rad or m] and F0 [N], the
        actuator at rest (zero torque)."""
        if self.ideal:
            return
        self.encoder.reset(theta0)
        self.force.reset(F0)
        self.actuator.reset(np.zeros(len(theta0)))

    def measure(self, theta: np.ndarray, F: np.ndarray, JT_pinv: Optional[np.ndarray] = None,
                J: Optional[np.ndarray] = None):
        """(theta_m (n,) [rad or m], F_m (m,) [N]) of the true joint values and contact force; JT_pinv (m, n), or
        the task Jacobian J (m, n) it is computed of, maps joint-torque noise to the force (source joint_torque;
        else unused)."""
        if self.ideal:
            return theta, F
        return self.encoder.measure(theta), self.force.measure(F, JT_pinv, J)

    @property
    def adds_gravity(self) -> bool:
        """True when the arm adds its own gravity torque after the drive (``sensors.actuator.adds_gravity``)."""
        return self.actuator is not None and self.actuator.adds_gravity

    def drive_command(self, tau_cmd: np.ndarray, G_model: Optional[np.ndarray] = None) -> np.ndarray:
        """What enters the drive's chain [N m]: tau_cmd, less the controller's gravity term G_model = G0(q_m) when
        the arm adds its own."""
        return tau_cmd - G_model if self.adds_gravity else tau_cmd

    def actuate(self, tau_cmd: np.ndarray, theta: np.ndarray, G_model: Optional[np.ndarray] = None,
                G_arm: Optional[np.ndarray] = None) -> np.ndarray:
        """The applied torque [N m] of the command tau_cmd at the true joint values theta (for the ripple).

        When the arm adds its own gravity (:attr:`adds_gravity`), the chain acts on tau_cmd - G_model (the
        controller's G0 at q_m) and the arm's G_arm (its actual G at the true q) is added after it, ripple-free."""
        if self.ideal:
            return tau_cmd
        if not self.actuator.adds_gravity:
            return self.actuator.apply(tau_cmd, theta)
        tau = self.actuator.apply(tau_cmd - G_model, theta)
        tau += G_arm
        return tau
