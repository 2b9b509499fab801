"""The ``hpf-pin`` command line.

    hpf-pin run [CONFIG] [--out DIR] [--duration S]
    hpf-pin compare CONFIG [--out DIR] [--duration S] [--workers N]


Errors become one line on stderr and a non-zero exit (2 for bad input, 1 for a run
that diverged); whatever was computed before is written first.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Optional, Sequence

from .errors import HpfPinError

__all__ = ["main"]


def _print_metrics(metrics: dict, stream=sys.stdout) -> None:
    from .metrics import METRIC_UNITS

    rows = [(k, METRIC_UNITS[k], metrics[k], metrics[k + "_full"]) for k in METRIC_UNITS]
    w = max(len(r[0]) for r in rows)
    print(f"{'metric':<{w}}  {'unit':<6} {'t >= settle':>12} {'full run':>12}", file=stream)
    for name, unit, a, b in rows:
        print(f"{name:<{w}}  {unit:<6} {a:>12.5g} {b:>12.5g}", file=stream)
    print(f"steps {metrics['steps']}, wall time {metrics['wall_time_s']:.2f} s", file=stream)


def save_run(result, cfg, out: Path, figure: bool = True) -> dict:
    """Write metrics.json, log.npz, config.yaml and figure.png of a run into ``out``."""
    import yaml

    from .metrics import compute_metrics

    out.mkdir(parents=True, exist_ok=True)
    result.save_npz(out / "log.npz")
    metrics = compute_metrics(result)
    metrics["name"] = cfg.name
    metrics["interrupted"] = result.interrupted
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    data = cfg.model_dump(mode="json", exclude={"base_dir"})
    data["robot"]["urdf"] = str(cfg.urdf_path().resolve())
    (out / "config.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    if figure and result.steps > 1:
        from .plots import plot_runs

        plot_runs([(f"{cfg.observer.type.upper()} + {cfg.controller.type.upper()}", result.arrays)],
                  result.K_minus, out / "figure.png", cfg.robot.task_axes, title=cfg.name)
    return metrics


def _cmd_run(args) -> int:
    from .config import load_config, preset_path
    from .scenario import build_scenario

    path = Path(args.config) if args.config else preset_path("paper")
    overrides = {"simulation.duration": args.duration} if args.duration is not None else None
    cfg = load_config(path, overrides)
    sim = build_scenario(cfg)
    out = Path(args.out) if args.out else Path("runs") / cfg.name
    print(f"hpf-pin: running {cfg.name} ({path}), {cfg.simulation.duration:g} s at dt = {cfg.simulation.dt:g} s",
          file=sys.stderr)
    result = sim.run(progress=not args.no_progress)
    metrics = save_run(result, cfg, out, figure=not args.no_figure)
    _print_metrics(metrics)
    print(f"wrote {out}/metrics.json, {out}/log.npz" + ("" if args.no_figure else f", {out}/figure.png"))
    if result.diverged:
        print(f"hpf-pin: error: the run diverged: {result.diverged}; the log up to then is in {out}", file=sys.stderr)
        return 1
    if result.interrupted:
        print(f"hpf-pin: interrupted at step {result.steps}; the log up to then is in {out}", file=sys.stderr)
        return 130
    return 0


def _cmd_compare(args) -> int:
    from .compare import run_comparison
    from .config import load_comparison

    overrides = {"simulation.duration": args.duration} if args.duration is not None else None
    cmp = load_comparison(args.config, overrides)
    out = Path(args.out) if args.out else Path("runs") / cmp.name
    names = ", ".join(c.name for c in cmp.scenarios)
    print(f"hpf-pin: comparing {len(cmp.scenarios)} runs of {cmp.name} ({names}) with {args.workers} workers",
          file=sys.stderr)
    entries = run_comparison(cmp, out, workers=args.workers)
    print((out / "comparison.md").read_text())
    print(f"wrote {out}/comparison.json, {out}/comparison.md, {out}/figure.png and {out}/<run>/log.npz")
    diverged = [e["name"] for e in entries if e.get("diverged")]
    if diverged:
        print(f"hpf-pin: error: runs diverged: {', '.join(diverged)}", file=sys.stderr)
        return 1
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hpf-pin", description="Observer-based hybrid position/force control on URDF arms")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run one scenario (default: the paper's Sect. 5 preset)")
    r.add_argument("config", nargs="?", help="scenario YAML (default: configs/paper_two_link.yaml)")
    r.add_argument("--out", help="output folder (default: runs/<name>)")
    r.add_argument("--duration", type=float, help="override simulation.duration [s]")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--no-figure", action="store_true", help="skip figure.png")
    r.set_defaults(func=_cmd_run)
    c = sub.add_parser("compare", help="run several methods on one scenario and compare them")
    c.add_argument("config", help="comparison YAML (a scenario plus runs:), e.g. configs/paper_case1.yaml")
    c.add_argument("--out", help="output folder (default: runs/<name>)")
    c.add_argument("--duration", type=float, help="override simulation.duration [s] of every run")
    c.add_argument("--workers", type=int, default=2, help="parallel processes (default: 2)")
    c.set_defaults(func=_cmd_compare)
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except HpfPinError as exc:
        print(f"hpf-pin: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hpf-pin: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
