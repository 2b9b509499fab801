"""What the live view costs the control loop: wall time of one run without a viewer,
and with one at several frame rates (drawing as fast as it computes, no pacing).

    python bench/viz_overhead.py [CONFIG] [--duration S]

"drawing" is the wall time spent inside the viewer's frames (meshcat requests), per
frame; periods without a frame pay one modulo in the on_step hook. The machine's load
makes "extra" noisy; "drawing" is the steadier figure.
"""

from __future__ import annotations

import argparse
import time

from hpf_pin.config import load_config, preset_path
from hpf_pin.scenario import build_scenario
from hpf_pin.viz import live_view, open_viewer


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("config", nargs="?", default=str(preset_path("paper")))
    p.add_argument("--duration", type=float, default=2.0, help="[s] simulated")
    p.add_argument("--repeat", type=int, default=3, help="runs per row; the fastest counts")
    args = p.parse_args(argv)
    cfg = load_config(args.config, {"simulation.duration": args.duration})
    sim = build_scenario(cfg)

    def timed(on_step=None) -> float:
        t0 = time.perf_counter()
        sim.run(on_step=on_step)
        return time.perf_counter() - t0

    base = min(timed() for _ in range(args.repeat))
    print(f"{cfg.name}, {args.duration:g} s simulated, {sim.duration / sim.dt:.0f} periods, best of {args.repeat}")
    print(f"{'frames/s':>9} {'frames':>7} {'run [s]':>8} {'extra [s]':>9} {'drawing [ms/frame]':>19}")
    print(f"{'none':>9} {0:>7} {base:>8.3f} {0:>9.3f} {'':>19}")
    viewer = open_viewer()
    try:
        for fps in (1, 10, 30, 100, 1000):
            best = None
            for _ in range(args.repeat):
                view = live_view(viewer, cfg, sim, fps=fps, realtime=False)
                wall = timed(view)
                if best is None or wall < best[0]:
                    best = (wall, view)
            wall, view = best
            per = 1e3 * view.draw_time / max(view.frames, 1)
            print(f"{fps:>9g} {view.frames:>7} {wall:>8.3f} {wall - base:>9.3f} {per:>19.3f}")
    finally:
        viewer.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
