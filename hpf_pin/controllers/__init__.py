"""Hybrid position/force controllers, one module each, and their registry."""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field

from .base import Controller, ControllerContext, Reference
from .hpftc import HPFTC, HPFTCConfig

__all__ = ["Controller", "ControllerContext", "Reference", "ControllerConfig", "CONTROLLERS",
           "build_controller"]

#: type name -> (config model, class). A new controller is a module plus one entry here.
CONTROLLERS = {
    "hpftc": (HPFTCConfig, HPFTC),
}

ControllerConfig = Annotated[Union[HPFTCConfig], Field(discriminator="type")]


def build_controller(cfg, ctx: ControllerContext) -> Controller:
    """The controller named by ``cfg.type``."""
    return CONTROLLERS[cfg.type][1](cfg, ctx)
