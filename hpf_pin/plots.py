"""The paper's figure panels (a) to (h) for one or several runs (matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["plot_runs", "position_axes"]

_AXES = ("x", "y", "z")


def position_axes(K_minus: np.ndarray, task_axes: Sequence[str] | None = None) -> list[tuple[int, str]]:
    """Task axes in the position-controlled subspace (non-zero diagonal of K-)."""
    names = list(task_axes) if task_axes is not None else list(_AXES[: len(K_minus)])
    return [(i, names[i] if i < len(names) else str(i)) for i in range(len(K_minus)) if K_minus[i, i] > 1e-6]


def _joint_groups(n: int) -> list[list[int]]:
    if n <= 2:
        return [[0], [1]] if n == 2 else [[0], []]
    half = (n + 1) // 2
    return [list(range(half)), list(range(half, n))]


def plot_runs(runs: Sequence[tuple[str, dict]], K_minus: np.ndarray, path: str | Path,
              task_axes: Sequence[str] | None = None, title: str = "") -> Path:
    """Write the 4 x 2 figure for ``runs`` = [(label, arrays), ...] to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(4, 2, figsize=(11, 12), sharex=True)
    ax = ax.ravel()
    pos = position_axes(K_minus, task_axes)
    first = runs[0][1]
    n = first["q"].shape[1]
    groups = _joint_groups(n)
    for k, (label, a) in enumerate(runs):
        t = a["t"]
        style = dict(lw=1.0, zorder=2 + len(runs) - k)  # the first run on top
        q_tilde = a["q_tilde"] if "q_tilde" in a else a["q"] - a["q_hat"]  # q (-) q^ [rad]
        for i, name in pos:
            ax[0].plot(t, a["X"][:, i], label=f"{label}: {name}" if len(pos) > 1 else label, **style)
            ax[2].plot(t, a["X"][:, i] - a["X_d"][:, i], label=f"{label}: {name}" if len(pos) > 1 else label, **style)
        for j in range(a["F"].shape[1]):
            ax[1].plot(t, a["F"][:, j], label=label, **style)
            ax[3].plot(t, a["F"][:, j] - a["F_d"][:, j], label=label, **style)
        for p, grp in enumerate(groups):
            for j in grp:
                jl = f"{label}: joint {j + 1}" if len(grp) > 1 else label
                ax[4 + p].plot(t, q_tilde[:, j], label=jl, **style)
                ax[6 + p].plot(t, a["v"][:, j] - a["v_hat"][:, j], label=jl, **style)
    t0 = first["t"]
    for i, name in pos:
        ax[0].plot(t0, first["X_d"][:, i], "k--", lw=1.0, label=f"desired {name}")
    for j in range(first["F"].shape[1]):
        ax[1].plot(t0, first["F_d"][:, j], "k--", lw=1.0, label="desired")
    pos_name = ", ".join(nm for _, nm in pos) or "-"
    jn = [", ".join(str(j + 1) for j in g) for g in groups]
    titles = [
        f"(a) position tracking ({pos_name}) [m]", "(b) force tracking [N]",
        f"(c) position error ({pos_name}) [m]", "(d) force error [N]",
        f"(e) position estimation error, joint {jn[0]} [rad]", f"(f) position estimation error, joint {jn[1]} [rad]",
        f"(g) velocity estimation error, joint {jn[0]} [rad/s]",
        f"(h) velocity estimation error, joint {jn[1]} [rad/s]",
    ]
    for a_, ttl in zip(ax, titles):
        a_.set_title(ttl, fontsize=9)
        a_.grid(True, alpha=0.3)
        a_.tick_params(labelsize=8)
    for a_ in ax[6:]:
        a_.set_xlabel("t [s]")
    ax[0].legend(fontsize=7, loc="best")
    ax[1].legend(fontsize=7, loc="best")
    if len(runs) > 1 or n > 2:
        for a_ in ax[2:]:
            a_.legend(fontsize=6, loc="best")
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
