"""Hybrid position/force controllers, one module each. Their configs and registry are in
:mod:`hpf_pin.methods`."""

from __future__ import annotations

from .base import Controller, ControllerContext, Reference
from .hpftc import HPFTC, HPFTCParams
from .ihpfc import IHPFC, IHPFCParams
from .nnahpfc import NNAHPFC, NNAHPFCParams
from .nnbrhfpc import NNBRHFPC, NNBRHFPCParams
from .raibert_craig import RaibertCraig, RaibertCraigParams

__all__ = ["Controller", "ControllerContext", "Reference", "HPFTC", "HPFTCParams", "IHPFC", "IHPFCParams",
           "NNAHPFC", "NNAHPFCParams", "NNBRHFPC", "NNBRHFPCParams", "RaibertCraig", "RaibertCraigParams"]
