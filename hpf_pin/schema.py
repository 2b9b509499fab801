"""Validated value types shared by every config model.

Numbers may be written as arithmetic expressions of ``pi`` and ``e`` (``pi/3``,
``-2*pi/3``), read by a small AST evaluator, never by ``eval``.
"""

from __future__ import annotations

import ast
import math
import operator
from typing import Annotated, Any, Literal, Union

from pydantic import AllowInfNan, BaseModel, BeforeValidator, ConfigDict

__all__ = ["Num", "Vec", "Gain", "AutoGain", "MatrixGain", "AUTO", "Strict", "safe_eval", "as_vector", "as_matrix",
           "spd_matrix"]

from .arrays import as_matrix, as_vector, spd_matrix  # noqa: E402  (re-exported for the config layer)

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
