"""The config layer of the methods: one registration per observer and controller.

Each method is one pydantic config class here, with its ``type`` string, its fields and
defaults, and ``build(ctx)``, which turns the validated section into plain numpy
parameters (``*Params``, in the algorithm's own module) and constructs the algorithm. The
algorithms themselves (:mod:`hpf_pin.observers`, :mod:`hpf_pin.controllers`) do not
import pydantic. A new method is one algorithm module plus one class here, registered
with ``@register``.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated, ClassVar, Literal, Optional, Union

import numpy as np
from pydantic import BaseModel, Field

from . import controllers as C
from . import observers as O
from .guards import MAX_RBF_NODES
from .rbf import rbf_for
from .robust import Robust
from .schema import AutoGain, Count, Flag, Gain, MatrixGain, Num, Pair, Strict, Vec, positive_or, ranges

__all__ = ["OBSERVERS", "CONTROLLERS", "ObserverConfig", "ControllerConfig", "build_observer", "build_controller",
           "RBFConfig", "RobustConfig", "register"]

OBSERVERS: dict[str, type] = {}  # type string -> config class
CONTROLLERS: dict[str, type] = {}


def register(kind: str, algorithm, params):
    """Class decorator: the config class of ``algorithm`` (built from ``params``), as an observer or controller."""

    def deco(cls):
        cls.algorithm, cls.params_class = algorithm, params
        (OBSERVERS if kind == "observer" else CONTROLLERS)[cls.model_fields["type"].default] = cls
        return cls

    return deco


def _plain(value, name: str, section: str, robot):
    """A validated value as the algorithms take it: numpy arrays, Robust, an RBF network."""
    if isinstance(value, RBFConfig):
        return rbf_for(value, robot, f"{section}.{name}")
    if isinstance(value, RobustConfig):
        return Robust(value.type, float(value.phi))
    if isinstance(value, GainRamp):
        return O.hgo.GainRamp(value.type, float(value.eps0), float(value.t_ramp))
    if isinstance(value, EstimateSaturation):
        return O.hgo.EstimateSaturation(value.type, np.asarray(value.v_max, dtype=float))
    if isinstance(value, BaseModel):
        return value
    if isinstance(value, (list, tuple)) and value and not isinstance(value[0], str):
        return np.asarray(value, dtype=float)
    return value


class _Method(Strict):
    """What every method's config shares: building the algorithm from plain parameters.

    ``main_gains`` are the fields ``hpf-pin tune`` (and ``compare --tune``) search by default: the
    few a control engineer would tune first, each log-uniformly around its value.
    """

    main_gains: ClassVar[tuple[str, ...]] = ()

    def gain_floor(self, dt: float) -> dict[str, float]:
        """The least value of a main gain this method accepts at control period ``dt`` [s] (none by default)."""
        return {}

    def params(self, robot, section: str):
        """The algorithm's ``*Params`` from this validated section."""
        names = [f.name for f in dataclasses.fields(self.params_class)]
        return self.params_class(**{k: _plain(getattr(self, k), k, section, robot) for k in names})

    def build(self, ctx):
        section = "observer" if type(self).model_fields["type"].default in OBSERVERS else "controller"
        return self.algorithm(self.params(ctx.nominal, section), ctx)


class RobustConfig(Strict):
    """``sign``: sgn(x) (the paper); ``sat``: sat(x/phi) with boundary layer phi (ERRATA 16)."""

    type: Literal["sign", "sat"] = "sign"
    phi: Annotated[Union[Literal["auto"], float], positive_or(("auto",))] = 1e-2  # boundary layer, in the switched
    # signal's unit


class RBFConfig(Strict):
    """Layout of a network on the input (q, v) of 2n values.

    ``diagonal`` uses ``range`` for every input (the paper: 20 nodes, [-5, 5], width 0.5).
    The other layouts normalise q over ``q_ranges`` (``limits`` = the URDF joint limits;
    [-pi, pi], the range of its angle, for a continuous joint) and v over ``v_range``
    [rad/s], and take ``width`` in normalised units. q is the chart: one value per DOF.
    """

    layout: Literal["diagonal", "ranges", "random", "grid"] = "diagonal"
    nodes: Count = Field(20, ge=1, le=MAX_RBF_NODES)
    width: Num = Field(0.5, gt=0)
    range: Pair = (-5.0, 5.0)
    q_ranges: Annotated[Union[Literal["limits", "auto"], list[tuple[float, float]]],
                        ranges(("limits", "auto"), single=False)] = "limits"
    v_range: Annotated[Union[Literal["auto"], tuple[float, float], list[tuple[float, float]]],
                       ranges(("auto",), single=True)] = (-2.0, 2.0)
    per_input: Count = Field(3, ge=2, le=100)
    seed: Count = Field(0, ge=0, le=2**63 - 1)


class GainRamp(Strict):
    """eps = 1/R(t), R rising linearly from 1/eps0 to 1/eps over t_ramp [s]."""

    type: Literal["ramp"] = "ramp"
    eps0: Num = Field(0.1, gt=0)  # [s] initial eps (small gain)
    t_ramp: Num = Field(1.0, gt=0)  # [s]


class EstimateSaturation(Strict):
    """The estimate leaving the observer is clipped to +-v_max [rad/s]."""

    type: Literal["saturation"] = "saturation"
    v_max: Gain = 5.0  # [rad/s], per joint or one for all


@register("observer", O.NNObserver, O.NNOParams)
class NNOConfig(_Method):
    """Gains of the NNO; defaults are the paper's Sect. 5.1."""

    type: Literal["nno"] = "nno"
    main_gains: ClassVar[tuple[str, ...]] = ("K1", "K2")
    K1: AutoGain = 10.0  # [1/s]
    K2: AutoGain = 400.0  # [1/s^2]
    gamma: Num = Field(5.0, ge=0)  # Gamma_o^-1 (the paper's Gamma = 0.2 I)
    psi_M: Num = Field(1e-8, ge=0)  # bound of ||Delta M|| [kg m^2]
    rho: AutoGain = 50.0  # rho_o [rad/s^2]
    robust: RobustConfig = RobustConfig()
    rbf: RBFConfig = RBFConfig()
    integrator: Literal["semi_implicit", "euler"] = "semi_implicit"
    model_term: Literal["paper", "nominal"] = "paper"  # "nominal": also feed forward -M0^-1 (C0 x^2 + G0)
    innovation: Literal["current", "previous"] = "current"  # which measurement x~1 uses (see module doc)
    q_hat0: Vec | None = None  # [rad] one per DOF (a continuous joint's angle); default: the measured q(0)
    v_hat0: Vec | None = None  # [rad/s]; default: zero


@register("observer", O.HighGainObserver, O.HGOParams)
class HGOConfig(_Method):
    """Gains of the HGO; defaults are the typical alpha1 = 9, alpha2 = 6, eps = 0.01, no model term."""

    type: Literal["hgo"] = "hgo"
    # eps alone: 1/eps is the observer's bandwidth, the high-gain knob; alpha1, alpha2 place
    # the poles' pattern (s^2 + alpha1 s + alpha2) and are kept, as in the HGO literature
    main_gains: ClassVar[tuple[str, ...]] = ("eps",)
    alpha1: Gain = 9.0  # [-]
    alpha2: Gain = 6.0  # [-]
    eps: Num = Field(0.01, gt=0)  # [s] final eps
    model_term: Flag = False  # add M0^-1 (tau - tau_e - C0 v^ - G0)
    anti_peaking: Optional[Union[GainRamp, EstimateSaturation]] = Field(None, discriminator="type")
    q_hat0: Vec | None = None  # [rad] one per DOF (a continuous joint's angle); default: the measured q(0)
    v_hat0: Vec | None = None  # [rad/s]; default: zero

    def gain_floor(self, dt: float) -> dict[str, float]:
        """eps [s] above the discretised observer's limit: r = dt/eps < 2/alpha1 and alpha2 r^2 + 2 alpha1 r < 4."""
        a1, a2 = np.asarray(self.alpha1, dtype=float), np.asarray(self.alpha2, dtype=float)
        r_max = np.minimum(2.0 / a1, (np.sqrt(a1**2 + 4.0 * a2) - a1) / a2)
        return {"eps": 1.01 * float(dt) / float(np.min(r_max))}  # 1 % inside the strict bound


@register("observer", O.FiniteDifferenceObserver, O.FDParams)
class FDConfig(_Method):
    """Cut-off of the low-pass; ``cutoff`` >= the Nyquist frequency means no filtering; ``auto``: the observer
    bandwidth of the auto gains, within the encoder noise's bound (hpf_pin.autogains)."""

    type: Literal["fd"] = "fd"
    main_gains: ClassVar[tuple[str, ...]] = ("cutoff",)
    cutoff: Annotated[Union[Literal["auto"], float], positive_or(("auto",))] = 50.0  # f_c [Hz]
    v_hat0: Vec | None = None  # [rad/s]; default: zero


@register("observer", O.OracleObserver, None)
class OracleConfig(_Method):
    """The plant's true velocity (no parameters)."""

    type: Literal["oracle"] = "oracle"
    main_gains: ClassVar[tuple[str, ...]] = ()

    def build(self, ctx):
        return self.algorithm(None, ctx)


class HybridGains(_Method):
    """The gains every sliding-variable controller shares; defaults are the paper's Sect. 5.1."""

    type: str  # each controller narrows this to its own Literal
    main_gains: ClassVar[tuple[str, ...]] = ("K_pp", "K_fp", "K_d")  # every hybrid controller's (NNAHPFC's too)
    K_pp: AutoGain = 25.0  # position error gain [1/s]
    K_fp: AutoGain = 100.0  # force error gain [1/s]
    K_d: MatrixGain = 200.0  # damping on s^ [N m s/rad]: scalar, per joint, or SPD (n x n) (K_v in the baselines)
    damping: Num = Field(0.0, ge=0)  # damped least squares for J+ [m]
    jdot_feedforward: Flag = False  # add -J+ dJ v^ to ddq_r
    K_np: AutoGain = 0.0  # null-space posture gain [1/s]; 0 is the paper's J- e^_x2 term


class RBFGains(HybridGains):
    """HybridGains plus an RBF network on (q, v^), its weight-law factor and a robust switch."""

    gamma: Num = Field(5.0, ge=0)  # the weight law's factor (Gamma^-1 in the paper's notation)
    robust: RobustConfig = RobustConfig()
    rbf: RBFConfig = RBFConfig()


@register("controller", C.HPFTC, C.HPFTCParams)
class HPFTCConfig(RBFGains):
    """Gains of the HPFTC; defaults are the paper's Sect. 5.1 (K_pp, K_fp, K_d, gamma = Gamma_c^-1
    with the paper's Gamma = 0.2 I, robust, rbf: see RBFGains)."""

    type: Literal["hpftc"] = "hpftc"
    rho: AutoGain = 50.0  # rho_c [N m]


@register("controller", C.IHPFC, C.IHPFCParams)
class IHPFCConfig(RBFGains):
    """Gains of the IHPFC reconstruction (K_pp, K_fp, K_d, gamma, robust, rbf: see RBFGains)."""

    type: Literal["ihpfc"] = "ihpfc"
    K_f: Gain = 0.0  # force error gain in J^T (lambda_d + K_f lambda~) [-]
    kappa: Num = Field(0.0, ge=0)  # e-modification [s/rad]
    delta0: Num = Field(0.0, ge=0)  # delta^(0) [N m]
    gamma_delta: Num = Field(50.0, ge=0)  # rate of the bound [N m / rad]
    delta_max: Optional[Num] = Field(None, gt=0)  # cap of delta^ [N m]; None: no cap


@register("controller", C.NNBRHFPC, C.NNBRHFPCParams)
class NNBRHFPCConfig(RBFGains):
    """Gains of the NNBRHFPC reconstruction (K_pp, K_fp, K_d, gamma, robust, rbf: see RBFGains)."""

    type: Literal["nnbrhfpc"] = "nnbrhfpc"
    K_f: Gain = 0.0  # force error gain in J^T (lambda_d + K_f lambda~) [-]
    sigma: Num = Field(0.0, ge=0)  # sigma-modification [1/s]
    rho: Gain = 50.0  # fixed robust bound [N m]


@register("controller", C.NNAHPFC, C.NNAHPFCParams)
class NNAHPFCConfig(HybridGains):
    """Gains of the NNAHPFC reconstruction (K_pp, K_fp, K_d: see HybridGains)."""

    type: Literal["nnahpfc"] = "nnahpfc"
    K_f: Gain = 0.0  # force error gain in J^T (lambda_d + K_f lambda~) [-]
    hidden: Count = Field(10, ge=1, le=MAX_RBF_NODES)  # hidden sigmoid nodes L
    F_W: Num = Field(5.0, ge=0)  # output-layer rate
    G_V: Num = Field(5.0, ge=0)  # hidden-layer rate
    kappa: Num = Field(0.0, ge=0)  # e-modification [s/rad]
    K_z: Num = Field(0.0, ge=0)  # robust gain [N m s/rad]
    Z_B: Num = Field(10.0, ge=0)  # bound of the ideal weights ||Z||_F
    input_scale: Gain = 1.0  # c, per input of (q, v^, dq_r, ddq_r) or one for all
    v_init: Num = Field(0.1, ge=0)  # V^(0) uniform in +-v_init
    seed: Count = Field(0, ge=0, le=2**63 - 1)


@register("controller", C.RaibertCraig, C.RaibertCraigParams)
class RaibertCraigConfig(_Method):
    """Gains: a critically damped 25 rad/s position loop and force loop by default."""

    type: Literal["raibert_craig"] = "raibert_craig"
    # the position loop's stiffness and damping and the force loop's proportional gain; K_Fv,
    # K_Fi (with K_Fv K_Fp > K_Fi for Hurwitz) and the null-space gains are kept
    main_gains: ClassVar[tuple[str, ...]] = ("K_p", "K_v", "K_Fp")
    K_p: Gain = 625.0  # position stiffness [1/s^2]
    K_v: Gain = 50.0  # position damping [1/s]
    K_Fp: Gain = 625.0  # force error gain [1/s^2]
    K_Fv: Gain = 50.0  # force rate gain [1/s]
    K_Fi: Gain = 2000.0  # force integral gain [1/s^3]; Hurwitz needs K_Fv K_Fp > K_Fi
    K_np: Gain = 100.0  # null-space posture stiffness [1/s^2]
    K_nv: Gain = 20.0  # null-space posture damping [1/s]
    damping: Num = Field(0.0, ge=0)  # damped least squares for J+ [m]


ObserverConfig = Annotated[Union[tuple(OBSERVERS.values())], Field(discriminator="type")]
ControllerConfig = Annotated[Union[tuple(CONTROLLERS.values())], Field(discriminator="type")]


def build_observer(cfg, ctx):
    """The observer of a validated ``observer`` section."""
    return cfg.build(ctx)


def build_controller(cfg, ctx):
    """The controller of a validated ``controller`` section."""
    return cfg.build(ctx)
