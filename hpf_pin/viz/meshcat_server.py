"""A meshcat server that listens on one address only, started as a subprocess.

meshcat's own ``meshcat-server`` serves its web page on every network interface. This
one serves it (HTTP and websocket, first free port from 7000) and its ZeroMQ command
socket (first free port from 6000) on ``--host``, 127.0.0.1 by default, so the viewer
is reachable from elsewhere only through a port forward the user sets up.

    python -m hpf_pin.viz.meshcat_server [--host 127.0.0.1]

prints ``zmq_url=...`` and ``web_url=...`` (one line each), then serves until killed.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
from typing import Optional, Sequence

__all__ = ["main"]


def _bridge_class():
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class OneHostBridge(ZMQWebSocketBridge):
        """meshcat's bridge, with the web server bound to ``self.host`` only."""

        def make_app(self):
            app = super().make_app()
            app.listen = functools.partial(app.listen, address=self.host)
            return app

    return OneHostBridge


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _stop_with_parent(bridge, pid: int, period_ms: float = 1000.0) -> None:
    """Stop serving once process ``pid`` is gone (killed without cleaning up after itself)."""
    import tornado.ioloop

    def check():
        if not _alive(pid) or os.getppid() != pid:
            bridge.ioloop.stop()

    tornado.ioloop.PeriodicCallback(check, period_ms).start()


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hpf_pin.viz.meshcat_server", description=__doc__.splitlines()[0])
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    p.add_argument("--zmq-url", default=None, help="ZeroMQ URL to bind (default tcp://HOST:6000 or the next free)")
    p.add_argument("--parent-pid", type=int, default=None, help="stop when this process is gone")
    args = p.parse_args(argv)
    bridge = _bridge_class()(zmq_url=args.zmq_url, host=args.host)
    if args.parent_pid is not None:
        _stop_with_parent(bridge, args.parent_pid)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    # Nothing else goes to stdout: the parent stops reading it after these two lines.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
