"""Screenshot of the live view of any scenario config, made by the project's own command.

    python bench/screenshot_viewer.py CONFIG OUT.png [--duration S] [--size WxH] [--budget MS]

Starts a meshcat server, runs ``hpf-pin run CONFIG --viz --zmq-url ...`` against it
(as fast as it computes), then saves what the viewer shows at the end of the run: the
server's scene, loaded in headless Chromium as one self-contained page
(:func:`tests._screenshot.screenshot_scene`). The live page would get the scene over
its websocket, which Chromium's virtual time does not wait for, so with a mesh arm
(UR5) the screenshot would be taken before the scene has arrived.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the screenshot helper is test tooling, in tests/, not in the package

from hpf_pin.cli import main as hpf_pin  # noqa: E402
from hpf_pin.viz import start_server  # noqa: E402
from tests._screenshot import screenshot_scene  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("config")
    p.add_argument("out")
    p.add_argument("--duration", type=float, default=None, help="override simulation.duration [s]")
    p.add_argument("--size", default="1000x700", help="WIDTHxHEIGHT [px]")
    p.add_argument("--budget", type=int, default=8000,
                   help="Chromium's virtual-time budget [ms]; it must cover loading the page")
    args = p.parse_args(argv)
    w, h = (int(x) for x in args.size.lower().split("x"))
    server = start_server()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            cmd = ["run", args.config, "--viz", "--zmq-url", server.zmq_url, "--viz-rate", "30",
                   "--out", str(Path(tmp) / "run"), "--no-progress", "--no-figure"]
            if args.duration is not None:
                cmd += ["--duration", str(args.duration)]
            rc = hpf_pin(cmd)
            if rc not in (0, 1):
                return rc
        screenshot_scene(server.zmq_url, args.out, size=(w, h), budget_ms=args.budget)
    finally:
        server.close()
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
