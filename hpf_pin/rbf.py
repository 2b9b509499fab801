"""Gaussian RBF networks, Eqs. (8) and (9), with the squared norm (ERRATA item 9).

xi_j(x) = exp(-||S (x - o) - c_j||^2 / delta_j^2), where S and o are an optional input
scaling and offset. Centre layouts:

- ``diagonal`` (the paper's): c_j = (a_j, ..., a_j), a_j in linspace(lo, hi, N);
- ``ranges``: per-input ranges, inputs normalised to [-1, 1] and centres on the
  diagonal of that box, so each input is covered over its own range;
- ``random``: N centres uniform in the normalised box (seeded);
- ``grid``: the full tensor grid of ``per_input`` points in the normalised box.
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from .errors import ConfigError
from .guards import MAX_RBF_SIZE
from .kernels.common import rbf_features

__all__ = ["RBFNetwork", "build_rbf", "rbf_for", "MAX_GRID"]

MAX_GRID = 20000  # nodes of a grid layout


class RBFNetwork:
    """Features xi(x) of N Gaussian nodes on a d-dimensional input."""

    def __init__(self, centres: np.ndarray, widths: np.ndarray, scale: Optional[np.ndarray] = None,
                 offset: Optional[np.ndarray] = None):
        self.centres = np.atleast_2d(np.asarray(centres, dtype=float))  # (N, d), scaled units
        self.N, self.d = self.centres.shape
        w = np.broadcast_to(np.asarray(widths, dtype=float), (self.N,)).copy()
        if np.any(w <= 0):
            raise ConfigError(f"rbf.width: must be > 0, got {w.min()}")
        self.widths = w
        self._inv_w2 = 1.0 / (w * w)
        self.scale = None if scale is None else np.asarray(scale, dtype=float).reshape(self.d)
        self.offset = None if offset is None else np.asarray(offset, dtype=float).reshape(self.d)
        self.scale_k = np.zeros(0) if self.scale is None else self.scale  # the kernels' "none" is empty
        self.offset_k = np.zeros(0) if self.offset is None else self.offset
        self.centres = np.ascontiguousarray(self.centres)

    def features(self, x: np.ndarray) -> np.ndarray:
        """xi(x), shape (N,), each in (0, 1]."""
        return rbf_features(np.asarray(x, dtype=float), self.centres, self._inv_w2, self.offset_k, self.scale_k)

    # ------------------------------------------------------------ layouts
    @classmethod
    def diagonal(cls, d: int, nodes: int, lo: float, hi: float, width: float) -> "RBFNetwork":
        """The paper's layout: nodes on the diagonal of [lo, hi]^d."""
        a = np.linspace(lo, hi, nodes)
        return cls(np.repeat(a[:, None], d, axis=1), width)

    @classmethod
    def from_ranges(cls, ranges: Sequence[Sequence[float]], nodes: int, width: float,
                    layout: str = "ranges", seed: int = 0, per_input: int = 3) -> "RBFNetwork":
        """Inputs normalised from their ranges to [-1, 1]; ``width`` in normalised units."""
        r = np.asarray(ranges, dtype=float)
        if r.ndim != 2 or r.shape[1] != 2 or np.any(r[:, 1] <= r[:, 0]):
            raise ConfigError(f"rbf.ranges: need one [low, high] with low < high per input, got {r.tolist()}")
        d = r.shape[0]
        offset = r.mean(axis=1)
        scale = 2.0 / (r[:, 1] - r[:, 0])
        if layout == "ranges":
            a = np.linspace(-1.0, 1.0, nodes)
            centres = np.repeat(a[:, None], d, axis=1)
        elif layout == "random":
            centres = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(nodes, d))
        elif layout == "grid":
            if per_input ** d > MAX_GRID:
                raise ConfigError(f"rbf.per_input: {per_input}: a grid of {per_input}^{d} = {per_input ** d:.3g} "
                                  f"nodes; at most {MAX_GRID} (fewer points per input, or another layout)")
            axes = np.meshgrid(*[np.linspace(-1.0, 1.0, per_input)] * d, indexing="ij")
            centres = np.stack([g.ravel() for g in axes], axis=1)
        else:
            raise ConfigError(f"rbf.layout: {layout!r} is not one of ['diagonal', 'ranges', 'random', 'grid']")
        return cls(centres, width, scale=scale, offset=offset)


# ------------------------------------------------------------------ config


def build_rbf(cfg, lower: np.ndarray, upper: np.ndarray, field: str) -> RBFNetwork:
    """The network for inputs (q, v) of an arm with joint limits [lower, upper] (n,) [rad]."""
    n = len(lower)
    if cfg.layout != "grid" and cfg.nodes * 2 * n > MAX_RBF_SIZE:
        raise ConfigError(f"{field}.nodes: {cfg.nodes}: {cfg.nodes} nodes x {2 * n} inputs is more than "
                          f"{MAX_RBF_SIZE} (the network's work per period); use fewer nodes")
    if cfg.layout == "diagonal":
        lo, hi = cfg.range
        if not hi > lo:
            raise ConfigError(f"{field}.range: need low < high, got {list(cfg.range)}")
        return RBFNetwork.diagonal(2 * n, cfg.nodes, lo, hi, cfg.width)
    if cfg.q_ranges == "limits":
        lo, hi = np.asarray(lower, float), np.asarray(upper, float)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ConfigError(f"{field}.q_ranges: the URDF has unbounded joints; give q_ranges explicitly")
        q_ranges = np.stack([lo, hi], axis=1)
    else:
        q_ranges = np.asarray(cfg.q_ranges, dtype=float)
        if q_ranges.shape != (n, 2):
            raise ConfigError(f"{field}.q_ranges: expected {n} [low, high] pairs, got {len(q_ranges)}")
    v = np.asarray(cfg.v_range, dtype=float)
    v_ranges = np.tile(v, (n, 1)) if v.shape == (2,) else v
    if v_ranges.shape != (n, 2):
        raise ConfigError(f"{field}.v_range: expected one [low, high] or {n} of them")
    try:
        return RBFNetwork.from_ranges(np.vstack([q_ranges, v_ranges]), cfg.nodes, cfg.width,
                                      layout=cfg.layout, seed=cfg.seed, per_input=cfg.per_input)
    except ConfigError as exc:  # its messages say "rbf.<field>": name the section too
        text = str(exc)
        raise ConfigError(f"{field}{text[3:]}" if text.startswith("rbf.") else text) from None


def rbf_for(cfg, robot, field: str) -> RBFNetwork:
    """The network of ``cfg`` on the inputs (chart(q), v) of ``robot`` (a RobotModel), within
    its joint limits in the chart (:meth:`RobotModel.position_limits`: [-pi, pi] for a
    continuous joint)."""
    return build_rbf(cfg, *robot.position_limits(), field)
