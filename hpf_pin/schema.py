"""Validated value types shared by every config model.

Numbers may be written as arithmetic expressions of ``pi`` and ``e`` (``pi/3``,
``-2*pi/3``), read by a small AST evaluator, never by ``eval``.
"""

from __future__ import annotations

import ast
import math
import operator
from typing import Annotated, Any, Literal, Sequence, Union

import numpy as np
from pydantic import AllowInfNan, BaseModel, BeforeValidator, ConfigDict

from .errors import ConfigError

__all__ = ["Num", "Vec", "Gain", "AutoGain", "MatrixGain", "AUTO", "Strict", "safe_eval", "as_vector", "as_matrix",
           "spd_matrix"]

_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNOPS = {ast.UAdd: operator.pos, ast.USub: operator.neg}
_NAMES = {"pi": math.pi, "e": math.e}
_FUNCS = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "radians": math.radians}


def safe_eval(text: str) -> float:
    """Value of an arithmetic expression of numbers, pi, e, + - * / ** and sqrt/sin/cos/radians."""

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id in _NAMES:
            return _NAMES[node.id]
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNOPS:
            return _UNOPS[type(node.op)](ev(node.operand))
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCS
                and len(node.args) == 1 and not node.keywords):
            return _FUNCS[node.func.id](ev(node.args[0]))
        raise ValueError(f"{text!r} is not a number or an arithmetic expression of pi and e")

    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError:
        raise ValueError(f"{text!r} is not a number or an arithmetic expression of pi and e") from None
    return float(ev(tree))


def _to_number(v: Any) -> Any:
    if isinstance(v, str):
        return safe_eval(v)
    return v


Num = Annotated[float, BeforeValidator(_to_number), AllowInfNan(False)]  # finite
Vec = list[Num]
Gain = Union[Num, list[Num]]  # a scalar (same for every component) or one per component
AUTO = "auto"
AutoGain = Union[Literal["auto"], Num, list[Num]]  # "auto": derived from the nominal model (hpf_pin.autogains)
MatrixGain = Union[Literal["auto"], Num, list[Num], list[list[Num]]]  # also a full (n x n) matrix


class Strict(BaseModel):
    """Base of every config model: unknown keys are errors."""

    model_config = ConfigDict(extra="forbid", frozen=True)


def as_vector(value: Union[float, Sequence[float]], size: int, field: str) -> np.ndarray:
    """Broadcast a scalar or check a list to ``size`` values, naming ``field`` on error."""
    if isinstance(value, str):
        raise ConfigError(f"{field}: {value!r} here needs the scenario builder, which resolves 'auto' gains "
                          "from the nominal model; give numbers when building an algorithm by hand")
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return np.full(size, float(a))
    if a.shape == (1,):
        return np.full(size, float(a[0]))
    if a.shape != (size,):
        raise ConfigError(f"{field}: expected a scalar or {size} values, got {a.size}")
    return a.copy()


def as_matrix(value, shape: tuple[int, int], field: str) -> np.ndarray:
    """A matrix of ``shape``; a scalar or vector gives a (scaled) diagonal."""
    if isinstance(value, str):
        as_vector(value, shape[0], field)  # the 'auto' message
    a = np.asarray(value, dtype=float)
    if a.ndim <= 1 and shape[0] == shape[1]:
        return np.diag(as_vector(a, shape[0], field))
    if a.shape != shape:
        raise ConfigError(f"{field}: expected shape {list(shape)}, got {list(a.shape)}")
    return a.copy()


def spd_matrix(value, size: int, field: str) -> np.ndarray:
    """A symmetric positive-definite (size x size) gain: a scalar, a diagonal or a full matrix."""
    K = as_matrix(value, (size, size), field)
    if not np.allclose(K, K.T, rtol=1e-10, atol=1e-12 * max(1.0, float(np.abs(K).max()))):
        raise ConfigError(f"{field}: a matrix gain must be symmetric, got {K.tolist()}")
    lam = np.linalg.eigvalsh(0.5 * (K + K.T))
    if not lam.min() > 0.0:
        raise ConfigError(f"{field}: must be positive definite (every component > 0 for a diagonal), "
                          f"got smallest eigenvalue {lam.min():.4g}")
    return 0.5 * (K + K.T)
