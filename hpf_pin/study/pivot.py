"""A study's metric pivoted by run and by grid fields: the markdown tables and heat-map figure of a results.csv.

    python -m hpf_pin.study.pivot DIR [--by FIELD,...] [--runs RUN,...] [--metrics METRIC,...]
        [--claim 'A<B']... [--claim-metric METRIC] [--markdown FILE] [--figure FILE] [--title TEXT]

Each metric is one table: a row per value of the ``--by`` fields (default: every swept or drawn field of
the table, in grid order), a column per run (default: every run, sorted by name).
A cell is the metric of that run there, in the unit of :data:`UNITS` (the mean over the cell's draws when
a study draws fields); a run that diverged shows ``diverged at t = T s``, one that failed ``failed [k]``
with its reason as note k under the tables, and a cell where only some draws ran to the end says how many.
``--claim 'A<B'`` decides, at every row, whether run A's ``--claim-metric`` (default the RMS velocity
estimation error) is below run B's: ``yes`` or ``no`` with both values, ``undecided`` when either did not
run to its end (a diverged run's metrics cover only the window before it diverged).
The figure has one heat map per metric (rows and columns as the tables; colour: log10 of the value, its
own scale per metric), side by side or, when that is wider than 16 in, one above the other; diverged
cells are dark with ``div``, failed cells grey with ``fail``.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Sequence

from ..errors import ConfigError, HpfPinError

__all__ = ["UNITS", "DEFAULT_METRICS", "Cell", "Pivot", "Claim", "read_study", "pivot", "markdown", "claim",
           "claim_markdown", "figure", "main"]

UNITS = {  # metric: (label, unit, scale from the table's SI value)
    "rms_force_error": ("RMS force error", "N", 1.0),
    "rms_force_error_full": ("RMS force error, whole run", "N", 1.0),
    "max_force_error": ("max force error", "N", 1.0),
    "rms_position_error": ("RMS position error", "mm", 1e3),
    "rms_position_error_full": ("RMS position error, whole run", "mm", 1e3),
    "max_position_error": ("max position error", "mm", 1e3),
    "rms_velocity_estimation_error": ("RMS velocity estimation error", "rad/s", 1.0),
    "rms_velocity_estimation_error_full": ("RMS velocity estimation error, whole run", "rad/s", 1.0),
    "rms_position_estimation_error": ("RMS position estimation error", "rad", 1.0),
    "rms_orientation_error": ("RMS orientation error", "rad", 1.0),
    "max_torque_ratio": ("max |tau| / limit", "-", 1.0),
    "wall_time_s": ("wall time", "s", 1.0),
}
DEFAULT_METRICS = ("rms_force_error", "rms_position_error", "rms_velocity_estimation_error")
MAX_WIDTH = 16.0  # [in] of a figure whose heat maps sit side by side; wider ones are stacked
_DIVERGED_AT = re.compile(r"\bt = (-?[0-9.]+(?:e[-+]?\d+)?) s\b")


@dataclass(frozen=True)
class Cell:
    """One run at one row of a table: the metric over the cell's runs that ran to the end (display units)."""

    value: Optional[float]  # the mean over the ok rows with a finite value; None: none
    n: int  # rows of the table in this cell
    ok: int  # of which ran to the end
    diverged: int
    failed: int
    t_diverged: Optional[float] = None  # [s] the earliest divergence in the cell
    notes: tuple = ()  # 1-based indices of the failed rows' reasons in Pivot.notes

    @property
    def status(self) -> str:
        """ok, diverged, failed (every row of the cell alike), mixed, or missing (no row)."""
        if self.n == 0:
            return "missing"
        for name, k in (("ok", self.ok), ("diverged", self.diverged), ("failed", self.failed)):
            if k == self.n:
                return name
        return "mixed"

    def text(self) -> str:
        """The cell as a table shows it."""
        status = self.status
        if status == "missing":
            return "-"
        if status == "diverged":
            return "diverged" + (f" at t = {self.t_diverged:.3g} s" if self.t_diverged is not None else "")
        if status == "failed":
            return f"failed [{', '.join(map(str, self.notes))}]"
        number = "-" if self.value is None else _number(self.value)
        if status == "ok":
            return number
        lost = ", ".join(f"{k} {what}" for k, what in ((self.diverged, "diverged"), (self.failed, "failed")) if k)
        return f"{number} ({self.ok} of {self.n} ran; {lost})"


@dataclass
class Pivot:
    """One metric of a study: its cells by row key (the ``by`` fields' values) and run."""

    metric: str
    by: list[str]
    keys: list[tuple]
    runs: list[str]
    cells: dict  # (key, run) -> Cell
    notes: list[str] = field(default_factory=list)  # failure reasons, each once

    @property
    def label(self) -> str:
        label, unit, _ = UNITS.get(self.metric, (self.metric, "", 1.0))
        return f"{label} [{unit}]" if unit else label


@dataclass(frozen=True)
class Claim:
    """Whether run ``a``'s metric is below run ``b``'s at one row: True, False, or None (undecided)."""

    key: tuple
    holds: Optional[bool]
    text: str


def _number(x: float) -> str:
    return f"{x:.3g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.2e}"


def _finite(v) -> Optional[float]:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else None


def read_study(folder: str | Path) -> tuple[list[str], list[dict]]:
    """(the table's swept and drawn fields, its rows with numbers as numbers) of DIR/results.csv."""
    from .report import typed_rows
    from .table import read_rows

    path = Path(folder) / "results.csv"
    if not path.is_file():
        raise ConfigError(f"{folder}: no results.csv in it (the folder of a `hpf-pin sweep --out DIR`)")
    header, _ = read_rows(path)
    if not {"run", "sample", "status"} <= set(header):
        raise ConfigError(f"{path}: not a study's results table (its header lacks run, sample or status)")
    fields = header[header.index("sample") + 1:header.index("status")]
    return fields, typed_rows(path)


def _ordered(values: list[tuple[int, object]]) -> list:
    """Distinct values in the order of their smallest grid point."""
    first: dict = {}
    for point, v in values:
        if v not in first or point < first[v]:
            first[v] = point
    return sorted(first, key=lambda v: first[v])


def _key(row: dict, by: Sequence[str]) -> tuple:
    return tuple(row.get(f) for f in by)


def _check_names(asked: Sequence[str], known: Sequence[str], option: str, what: str) -> None:
    for name in asked:
        if name not in known:
            raise ConfigError(f"{option}: {name!r}: no such {what} in the table; {what}s: {', '.join(map(str, known))}")


def pivot(rows: list[dict], metric: str, by: Sequence[str], runs: Optional[Sequence[str]] = None,
          notes: Optional[list[str]] = None) -> Pivot:
    """``metric`` of ``rows`` by the ``by`` fields' values (rows of the table) and by run (columns). Failure
    reasons go to ``notes`` (a list several pivots share, so their notes are numbered once), else a new one."""
    if rows and metric not in rows[0]:
        raise ConfigError(f"--metrics: {metric!r}: no such column in the table")
    point = [(r.get("point") if isinstance(r.get("point"), int) else 0) for r in rows]
    known = sorted({str(r.get("run")) for r in rows})  # every run has every point: no order of its own
    runs = list(known if runs is None else runs)
    _check_names(runs, known, "--runs", "run")
    keys = _ordered([(p, _key(r, by)) for p, r in zip(point, rows)])
    scale = UNITS.get(metric, ("", "", 1.0))[2]
    groups = defaultdict(list)
    for r in rows:
        groups[(_key(r, by), r.get("run"))].append(r)
    notes = [] if notes is None else notes
    cells = {}
    for key in keys:
        for run in runs:
            cells[(key, run)] = _cell(groups.get((key, run), []), metric, scale, notes)
    return Pivot(metric, list(by), keys, runs, cells, notes)


def _cell(rs: list[dict], metric: str, scale: float, notes: list[str]) -> Cell:
    status = [r.get("status") for r in rs]
    xs = [_finite(r.get(metric)) for r, s in zip(rs, status) if s == "ok"]
    xs = [x * scale for x in xs if x is not None]
    times = [_diverged_at(r.get("diverged")) for r, s in zip(rs, status) if s == "diverged"]
    times = [t for t in times if t is not None]
    mine = []
    for r, s in zip(rs, status):
        if s == "failed":
            reason = " ".join(str(r.get("error") or "no reason given").split())
            if reason not in notes:
                notes.append(reason)
            if notes.index(reason) + 1 not in mine:
                mine.append(notes.index(reason) + 1)
    return Cell(sum(xs) / len(xs) if xs else None, len(rs), status.count("ok"), status.count("diverged"),
                status.count("failed"), min(times) if times else None, tuple(mine))


def _diverged_at(message) -> Optional[float]:
    m = _DIVERGED_AT.search(str(message or ""))
    return float(m.group(1)) if m else None


def _show(v) -> str:
    return _number(v) if isinstance(v, float) else str(v)


def markdown(p: Pivot, title: Optional[str] = None) -> str:
    """The pivot as a markdown table (a heading line first when ``title``); notes are :func:`notes_markdown`'s."""
    head = [*p.by, *p.runs]
    lines = [f"**{title}**", ""] if title else []
    lines += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key in p.keys:
        lines.append("| " + " | ".join([*map(_show, key), *(p.cells[(key, run)].text() for run in p.runs)]) + " |")
    return "\n".join(lines) + "\n"


def notes_markdown(notes: Sequence[str]) -> str:
    """The failure reasons a table's ``failed [k]`` cells refer to."""
    return "".join(f"[{k}] {reason}\n\n" for k, reason in enumerate(notes, 1))


def claim(p: Pivot, a: str, b: str) -> list[Claim]:
    """At each row of ``p``: whether run ``a``'s value is below run ``b``'s (both must have run to the end)."""
    _check_names([a, b], p.runs, "--claim", "run")
    out = []
    for key in p.keys:
        ca, cb = p.cells[(key, a)], p.cells[(key, b)]
        lost = [f"{run} {c.status}" for run, c in ((a, ca), (b, cb)) if c.status != "ok" or c.value is None]
        if lost:
            out.append(Claim(key, None, "undecided: " + ", ".join(lost)))
            continue
        holds = ca.value < cb.value
        out.append(Claim(key, holds, f"{'yes' if holds else 'no'}: {_number(ca.value)} "
                                     f"{'<' if holds else '>='} {_number(cb.value)}"))
    return out


def claim_markdown(p: Pivot, claims: dict[str, list[Claim]]) -> str:
    """The claims (name ``A<B`` -> its verdicts at each row of ``p``) as one markdown table, then one line per
    value of the first ``by`` field counting where each claim holds."""
    names = list(claims)
    lines = ["| " + " | ".join([*p.by, *names]) + " |", "|" + "---|" * (len(p.by) + len(names))]
    for i, key in enumerate(p.keys):
        lines.append("| " + " | ".join([*map(_show, key), *(claims[n][i].text for n in names)]) + " |")
    if p.by:
        lines.append("")
        groups = _ordered([(i, key[0]) for i, key in enumerate(p.keys)])
        for g in groups:
            parts = []
            for n in names:
                mine = [c.holds for c in claims[n] if c.key[0] == g]
                parts.append(f"{n} holds at {mine.count(True)} of {len(mine)}"
                             + (f" ({mine.count(None)} undecided)" if None in mine else ""))
            lines.append(f"- {p.by[0]} = {_show(g)}: " + "; ".join(parts))
    return "\n".join(lines) + "\n"


def figure(pivots: Sequence[Pivot], path: Path, title: str = "") -> Path:
    """One heat map per pivot, side by side (rows: the ``by`` values; columns: the runs)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..outputs import replacing

    n_rows, n_runs = len(pivots[0].keys), len(pivots[0].runs)
    width, height = max(3.0, 0.75 * n_runs + 0.8), 0.32 * n_rows + 2.0  # [in] of one heat map
    across = width * len(pivots) + 2.2 <= MAX_WIDTH  # side by side, else one above the other
    shape = (1, len(pivots)) if across else (len(pivots), 1)
    size = (width * len(pivots) + 2.2, height) if across else (width + 2.2, height * len(pivots))
    fig, axes = plt.subplots(*shape, figsize=size, squeeze=False)
    for j, p in enumerate(pivots):
        _heat(axes[0][j] if across else axes[j][0], p, np, labels=(j == 0 or not across))
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 1 - (0.45 / size[1] if title else 0)))  # the title's line clear of the maps
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return path


def _heat(ax, p: Pivot, np, labels: bool) -> None:
    """One pivot as a heat map of log10 of its values, each cell written out."""
    vals = np.full((len(p.keys), len(p.runs)), np.nan)
    for i, key in enumerate(p.keys):
        for j, run in enumerate(p.runs):
            c = p.cells[(key, run)]
            if c.value is not None and c.value > 0 and c.status in ("ok", "mixed"):
                vals[i, j] = math.log10(c.value)
    from matplotlib import colormaps
    from matplotlib.patches import Rectangle

    finite = vals[np.isfinite(vals)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    ax.imshow(np.ma.masked_invalid(vals), cmap=colormaps["viridis"], vmin=lo, vmax=max(hi, lo + 1e-9), aspect="auto")
    for i, key in enumerate(p.keys):
        for j, run in enumerate(p.runs):
            c = p.cells[(key, run)]
            text, face = {"diverged": ("div", "#3b0d0d"), "failed": ("fail", "#bdbdbd"),
                          "missing": ("-", "#ffffff")}.get(c.status, (None, None))
            if face is not None:
                ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, facecolor=face, edgecolor="white", lw=0.5))
                ax.text(j, i, text, ha="center", va="center", fontsize=7,
                        color="white" if c.status == "diverged" else "black")
            elif c.value is not None:
                dark = np.isfinite(vals[i, j]) and (vals[i, j] - lo) < 0.45 * (hi - lo + 1e-12)
                ax.text(j, i, _number(c.value) + ("*" if c.status == "mixed" else ""), ha="center", va="center",
                        fontsize=7, color="white" if dark else "black")
    ax.set_xticks(range(len(p.runs)))
    ax.set_xticklabels(p.runs, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(p.keys)))
    ax.set_yticklabels([", ".join(map(_show, k)) for k in p.keys] if labels else [], fontsize=8)
    if labels and p.by:
        ax.set_ylabel(", ".join(p.by), fontsize=8)
    ax.set_title(p.label + ", colour log10", fontsize=9)


def _list(text: Optional[str]) -> Optional[list[str]]:
    return None if text is None else [w.strip() for w in text.split(",") if w.strip()]


def _claims(texts: Sequence[str]) -> list[tuple[str, str, str]]:
    out = []
    for text in texts:
        parts = text.split("<")
        if len(parts) != 2 or not all(x.strip() for x in parts):
            raise ConfigError(f"--claim: {text!r}: expected RUN_A<RUN_B (A's metric below B's)")
        a, b = parts[0].strip(), parts[1].strip()
        out.append((f"{a} < {b}", a, b))  # spaced: a '<' before a letter would read as an HTML tag
    return out


def report(folder: str | Path, by: Optional[Sequence[str]] = None, runs: Optional[Sequence[str]] = None,
           metrics: Sequence[str] = DEFAULT_METRICS, claims: Sequence[str] = (),
           claim_metric: str = "rms_velocity_estimation_error") -> tuple[str, list[Pivot]]:
    """(the markdown of a study folder's tables, notes and claims, the metrics' pivots)."""
    fields, rows = read_study(folder)
    if not rows:
        raise ConfigError(f"{folder}: results.csv has no rows yet")
    by = list(fields if by is None else by)
    _check_names(by, fields, "--by", "field")
    notes: list[str] = []
    pivots = [pivot(rows, m, by, runs, notes) for m in metrics]
    parts = [markdown(p, p.label) for p in pivots]
    if claims:
        cp = pivot(rows, claim_metric, by, runs=None)
        verdicts = {name: claim(cp, a, b) for name, a, b in _claims(claims)}
        parts.append(claim_markdown(cp, verdicts) if cp.by else "")
        parts[-1] = f"**{UNITS.get(claim_metric, (claim_metric,))[0]}: {', '.join(verdicts)}**\n\n" + parts[-1]
    if notes:
        parts.append(notes_markdown(notes))
    return "\n".join(parts), pivots


def main(argv: Optional[Sequence[str]] = None) -> int:
    """The command (module docstring); 0 when it wrote its files, 2 for bad input (one ``hpf-pin: error:`` line)."""
    ap = argparse.ArgumentParser(prog="python -m hpf_pin.study.pivot", description=__doc__.split("\n\n")[0])
    ap.add_argument("folder", metavar="DIR", help="a study's folder (hpf-pin sweep --out DIR)")
    ap.add_argument("--by", help="the fields of a table's rows, comma-separated (default: every field of the table)")
    ap.add_argument("--runs", help="the runs (columns) and their order, comma-separated (default: all)")
    ap.add_argument("--metrics", default=",".join(DEFAULT_METRICS), help="one table and one heat map per metric")
    ap.add_argument("--claim", action="append", default=[], metavar="A<B", help="decide A's metric < B's per row")
    ap.add_argument("--claim-metric", default="rms_velocity_estimation_error", help="the metric of --claim")
    ap.add_argument("--markdown", metavar="FILE", help="the tables' file (default: DIR/pivot.md)")
    ap.add_argument("--figure", metavar="FILE", help="the heat maps' file (default: DIR/pivot.png)")
    ap.add_argument("--title", default="", help="the figure's title")
    args = ap.parse_args(argv)
    try:
        text, pivots = report(args.folder, _list(args.by), _list(args.runs), _list(args.metrics) or DEFAULT_METRICS,
                              args.claim, args.claim_metric)
        from ..outputs import write_text

        md = Path(args.markdown or Path(args.folder) / "pivot.md")
        png = Path(args.figure or Path(args.folder) / "pivot.png")
        for p in (md, png):
            if not p.parent.is_dir():
                raise ConfigError(f"{p}: its folder {p.parent} does not exist")
        write_text(md, text)
        figure(pivots, png, args.title)
    except HpfPinError as exc:
        print("hpf-pin: error: " + " ".join(str(exc).split()), file=sys.stderr)
        return 2
    print(f"wrote {md}, {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
