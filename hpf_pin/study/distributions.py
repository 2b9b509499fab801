"""Monte-Carlo distributions of a sweep: ``uniform(a,b)``, ``normal(m,s)``,
``loguniform(a,b)`` and ``choice(a,b,...)``, drawn from a seeded numpy Generator."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np
import yaml

from ..configio import abbreviated, yaml_document
from ..errors import ConfigError
from ..schema import safe_eval

__all__ = ["Distribution", "parse_distribution", "KINDS"]

KINDS = {"uniform": "uniform(a,b), a < b", "normal": "normal(m,s), s > 0",
         "loguniform": "loguniform(a,b), 0 < a < b", "choice": "choice(a,b,...), one or more values"}
_CALL = re.compile(r"^\s*([a-z]+)\s*\((.*)\)\s*$", re.S)


@dataclass(frozen=True)
class Distribution:
    """One field's distribution; ``text`` is how it was written."""

    kind: str
    args: tuple
    text: str

    def draw(self, rng: np.random.Generator) -> Any:
        """One value (a float; for ``choice``, one of its values as written)."""
        a = self.args
        if self.kind == "uniform":
            return float(rng.uniform(a[0], a[1]))
        if self.kind == "normal":
            return float(rng.normal(a[0], a[1]))
        if self.kind == "loguniform":
            return float(math.exp(rng.uniform(math.log(a[0]), math.log(a[1]))))
        return a[int(rng.integers(len(a)))]

    def center(self) -> Any:
        """A typical value: the middle (geometric for loguniform), the mean, the first choice."""
        a = self.args
        if self.kind == "uniform":
            return 0.5 * a[0] + 0.5 * a[1]  # not (a + b) / 2, which overflows near the largest float
        if self.kind == "normal":
            return a[0]
        if self.kind == "loguniform":
            return math.sqrt(a[0]) * math.sqrt(a[1])
        return a[0]

    def bounds(self) -> tuple[float, float]:
        """(low, high) of a uniform or loguniform one (for Optuna)."""
        return float(self.args[0]), float(self.args[1])


def _number(text: str, where: str) -> float:
    try:
        x = safe_eval(text.strip())
    except (ValueError, ArithmeticError) as exc:
        raise ConfigError(f"{where}: {abbreviated(text)!r}: {exc}") from None
    return float(x)


def parse_distribution(text: Any, where: str) -> Distribution:
    """A Distribution from ``uniform(0.7, 1.3)`` and the like (ConfigError naming ``where``)."""
    allowed = "; ".join(KINDS.values())
    m = _CALL.match(text) if isinstance(text, str) else None
    if m is None or m.group(1) not in KINDS:
        raise ConfigError(f"{where}: {text!r}: not a distribution; expected {allowed}")
    kind, inner = m.group(1), m.group(2)
    if kind == "choice":
        try:
            values = yaml_document("[" + inner + "]", where)
        except yaml.YAMLError:
            values = None
        if not isinstance(values, list) or not values or any(v is None for v in values):
            raise ConfigError(f"{where}: {text!r}: expected {KINDS['choice']}")
        return Distribution(kind, tuple(values), text.strip())
    parts = inner.split(",")
    if len(parts) != 2:
        raise ConfigError(f"{where}: {text!r}: {kind} takes 2 numbers, got {len(parts)}; expected {KINDS[kind]}")
    a, b = (_number(p, where) for p in parts)
    if kind == "normal" and not b > 0:
        raise ConfigError(f"{where}: {text!r}: the standard deviation must be > 0, got {b:g}")
    if kind in ("uniform", "loguniform") and not a < b:
        raise ConfigError(f"{where}: {text!r}: expected a < b, got a = {a:g}, b = {b:g}")
    if kind == "loguniform" and not a > 0:
        raise ConfigError(f"{where}: {text!r}: loguniform needs 0 < a, got a = {a:g}")
    return Distribution(kind, (a, b), text.strip())
