"""Sensor profiles: the sensors and actuators of a real arm, ``configs/sensors/NAME.yaml``.

A scenario selects one with ``sensors: {profile: NAME}``. When the config is parsed
(:func:`hpf_pin.config.parse_config`, which every run, sweep and tuning goes through), the
profile's ``sensors:`` mapping is merged UNDER the scenario's own ``sensors`` section: the
scenario's fields win, mappings merge recursively, lists and scalars replace. So
``--set sensors.profile=NAME`` and ``--set sensors.force.noise_std=...`` both work in a sweep.
The encoder resolution is one choice: a scenario giving ``counts_per_rev`` or ``step`` replaces
the profile's resolution (its ``counts_per_rev``, ``step`` and ``prismatic_step``) whole.

A profile file holds ``description`` (text), ``simulation_dt`` [s] (the arm's control period) and
``sensors`` (fields of :class:`hpf_pin.config.SensorsConfig`, without ``profile`` and ``seed``). The
period applies only where a scenario asks for it: ``simulation.dt: profile`` is replaced, when the
config is parsed, by the selected profile's ``simulation_dt``, so a sweep over ``sensors.profile`` runs
each profile at its own period; any other ``simulation.dt`` stays as written. Profiles are found in the
``configs/sensors`` folder of the source checkout, beside the presets (:data:`PROFILE_DIR`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .configio import deep_merge, read_yaml_file, show
from .errors import ConfigError
from .names import nearest_hint
from .schema import number

__all__ = ["PROFILE_DIR", "PROFILE_PERIOD", "SensorProfile", "profile_names", "read_profile", "with_profile"]

PROFILE_DIR = Path(__file__).resolve().parent.parent / "configs" / "sensors"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]{0,99}$")  # a file name inside PROFILE_DIR
_KEYS = ("description", "simulation_dt", "sensors")
PROFILE_PERIOD = "profile"  # simulation.dt: profile, the selected profile's simulation_dt
_RESOLUTION = ("counts_per_rev", "step", "prismatic_step")  # one choice: the scenario's replaces the profile's


@dataclass(frozen=True)
class SensorProfile:
    """One profile file, as read: its text, the arm's control period [s] and its ``sensors`` mapping."""

    name: str
    description: str
    simulation_dt: float | None
    sensors: dict


def profile_names() -> list[str]:
    """The shipped profiles, sorted."""
    if not PROFILE_DIR.is_dir():
        return []
    return sorted(p.stem for p in PROFILE_DIR.glob("*.yaml") if _NAME.match(p.stem))


def _unknown(name: Any, field: str) -> ConfigError:
    names = profile_names()
    if not names:
        return ConfigError(f"{field}: {show(name)}: no sensor profiles found ({PROFILE_DIR} is missing: profiles "
                           "ship with the source checkout)")
    hint = nearest_hint(str(name), names, "profiles") if isinstance(name, str) else f"profiles: {names}"
    return ConfigError(f"{field}: {show(name)}: no such sensor profile ({PROFILE_DIR}/NAME.yaml); {hint}")


def read_profile(name: Any, field: str = "sensors.profile") -> SensorProfile:
    """The profile ``name`` (ConfigError naming ``field`` for an unknown name or a malformed file)."""
    if not isinstance(name, str) or not _NAME.match(name) or not (PROFILE_DIR / f"{name}.yaml").is_file():
        raise _unknown(name, field)
    path = PROFILE_DIR / f"{name}.yaml"
    data = read_yaml_file(path, f"{field}: {name!r}: file")
    if not isinstance(data, dict) or not isinstance(data.get("sensors"), dict):
        raise ConfigError(f"{path}: expected a mapping with a sensors: mapping (and description:, simulation_dt:)")
    extra = sorted(set(data) - set(_KEYS))
    if extra:
        raise ConfigError(f"{path}: {extra[0]}: unknown key; allowed keys: {', '.join(_KEYS)}")
    inner = sorted({"profile", "seed"} & set(data["sensors"]))
    if inner:
        raise ConfigError(f"{path}: sensors.{inner[0]}: a profile describes hardware; {inner[0]} belongs to the "
                          "scenario")
    dt = data.get("simulation_dt")
    if dt is not None:
        try:
            dt = number(dt)
        except ValueError as exc:
            raise ConfigError(f"{path}: simulation_dt: {show(dt)}: {exc}") from None
        if not dt > 0:
            raise ConfigError(f"{path}: simulation_dt: {dt:g}: expected a control period > 0 [s]")
    return SensorProfile(name, str(data.get("description", "")), dt, data["sensors"])


def with_profile(data: Any, source: str = "config") -> Any:
    """A config mapping with its ``sensors.profile`` merged under its ``sensors`` section and a
    ``simulation.dt: profile`` replaced by that profile's ``simulation_dt`` (``data`` itself, untouched,
    when it asks for neither). ConfigError for ``dt: profile`` without a profile, or with one that gives
    no period."""
    if not isinstance(data, dict):
        return data
    own = data.get("sensors")
    profile = None
    if isinstance(own, dict) and own.get("profile") is not None:
        profile = read_profile(own["profile"], f"{source}: sensors.profile")
        base = dict(profile.sensors)
        jp_own = own.get("joint_position")
        if isinstance(jp_own, dict) and isinstance(base.get("joint_position"), dict) and (
                "counts_per_rev" in jp_own or "step" in jp_own):
            base["joint_position"] = {k: v for k, v in base["joint_position"].items() if k not in _RESOLUTION}
        data = {**data, "sensors": deep_merge(base, own)}
    return _with_period(data, profile, source)


def _with_period(data: dict, profile: SensorProfile | None, source: str) -> dict:
    """``data`` with ``simulation.dt: profile`` replaced by ``profile``'s simulation_dt [s]."""
    sim = data.get("simulation")
    if not isinstance(sim, dict) or not (isinstance(sim.get("dt"), str) and sim["dt"] == PROFILE_PERIOD):
        return data
    if profile is None:
        raise ConfigError(f"{source}: simulation.dt: {PROFILE_PERIOD!r}: the control period of the sensor profile, "
                          "but the config selects none; give sensors.profile (one of "
                          f"{', '.join(profile_names()) or 'none found'}) or a period [s]")
    if profile.simulation_dt is None:
        raise ConfigError(f"{source}: simulation.dt: {PROFILE_PERIOD!r}: sensor profile {profile.name!r} "
                          f"({PROFILE_DIR / (profile.name + '.yaml')}) gives no simulation_dt; give a period [s]")
    return {**data, "simulation": {**sim, "dt": profile.simulation_dt}}
