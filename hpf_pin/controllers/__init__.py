"""Hybrid position/force controllers, one module each, and their registry."""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field

from .base import Controller, ControllerContext, Reference
from .hpftc import HPFTC, HPFTCConfig
from .ihpfc import IHPFC, IHPFCConfig
from .nnahpfc import NNAHPFC, NNAHPFCConfig
from .nnbrhfpc import NNBRHFPC, NNBRHFPCConfig
from .raibert_craig import RaibertCraig, RaibertCraigConfig

__all__ = ["Controller", "ControllerContext", "Reference", "ControllerConfig", "CONTROLLERS",
           "build_controller"]

#: type name -> (config model, class). A new controller is a module plus one entry here.
CONTROLLERS = {
    "hpftc": (HPFTCConfig, HPFTC),
    "ihpfc": (IHPFCConfig, IHPFC),
    "nnbrhfpc": (NNBRHFPCConfig, NNBRHFPC),
    "nnahpfc": (NNAHPFCConfig, NNAHPFC),
    "raibert_craig": (RaibertCraigConfig, RaibertCraig),
}

#: the config union, derived from the registry
ControllerConfig = Annotated[Union[tuple(c for c, _ in CONTROLLERS.values())], Field(discriminator="type")]


def build_controller(cfg, ctx: ControllerContext) -> Controller:
    """The controller named by ``cfg.type``."""
    return CONTROLLERS[cfg.type][1](cfg, ctx)
