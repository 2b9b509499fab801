"""``hpf-pin init ROBOT --sensors PROFILE``: the scenario measured and actuated as a sensor profile says.

The written scenario names the profile (``sensors: {profile: NAME}``, merged when the config is parsed) and runs
at the profile's control period (its ``simulation_dt``). The gains stay ``auto``: they take the profile's delays,
lags, noise and rate limit into account (docs/gains.md, "Gains for real sensors").
"""

from __future__ import annotations

from typing import Optional

from .sensor_profiles import SensorProfile, read_profile

__all__ = ["read", "apply", "comments", "header", "flag"]


def read(name: Optional[str]) -> Optional[SensorProfile]:
    """The profile ``--sensors`` names (None without it); a ConfigError naming --sensors, the value and the
    profiles, nearest first, for an unknown one."""
    return None if name is None else read_profile(name, "--sensors")


def apply(data: dict, profile: Optional[SensorProfile]) -> dict:
    """The scenario mapping with the profile's section and control period (``data`` itself without one)."""
    if profile is None:
        return data
    out = dict(data)
    if profile.simulation_dt is not None:
        out["simulation"] = {**data["simulation"], "dt": float(profile.simulation_dt)}
    out["sensors"] = {"profile": profile.name}
    return out


def comments(profile: Optional[SensorProfile]) -> dict:
    """Comments by dotted key for the profile's entries."""
    if profile is None:
        return {}
    out = {"sensors": (f"measured and actuated as configs/sensors/{profile.name}.yaml says ({profile.description}); "
                       "its fields are merged under this section when the config is parsed: give any of them here to "
                       "change it")}
    if profile.simulation_dt is not None:
        out["simulation.dt"] = "[s] the profile's control period (simulation_dt)"
    return out


def header(profile: Optional[SensorProfile]) -> str:
    """A sentence of the header (empty without a profile)."""
    if profile is None:
        return ""
    return (f" The sensors and drives are the {profile.name} profile's; the `auto` gains take its delays, lags, "
            "noise and rate limit into account (docs/gains.md).")


def flag(profile: Optional[SensorProfile]) -> str:
    """The command line's ``--sensors`` part (empty without a profile)."""
    return "" if profile is None else f" --sensors {profile.name}"
