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
import contextlib
import functools
import io
import ipaddress
import os
import re
import socket
import sys
from typing import Optional, Sequence

from ..errors import ConfigError, HpfPinError, ViewerError

__all__ = ["main", "check_host"]

_LABEL = r"[A-Za-z0-9](?:[A-Za-z0-9-]{0,61}[A-Za-z0-9])?"
_HOST_NAME = re.compile(rf"^(?=.{{1,253}}$){_LABEL}(?:\.{_LABEL})*\.?$")  # RFC 1123


def check_host(host: str, field: str = "--host") -> str:
    """``host`` as an address the server can listen on: an IPv4 address or a host name that resolves to one,
    of this machine (ConfigError naming ``field`` otherwise). A literal address needs no name lookup."""
    text = str(host).strip()
    allowed = "give an IPv4 address of this machine such as 127.0.0.1 (0.0.0.0: every interface) or its host name"
    try:
        literal = ipaddress.ip_address(text.strip("[]"))
    except ValueError:
        literal = None
    if literal is not None and literal.version == 6:
        raise ConfigError(f"{field}: {text!r}: an IPv6 address; the meshcat server listens on IPv4 only: {allowed}")
    if literal is None and not _HOST_NAME.match(text):
        raise ConfigError(f"{field}: {text[:100]!r}: not an IP address or a host name; {allowed}")
    try:
        address = socket.getaddrinfo(text, None, socket.AF_INET, socket.SOCK_STREAM)[0][4][0]
    except (socket.gaierror, UnicodeError) as exc:
        raise ConfigError(f"{field}: {text!r}: the host name does not resolve to an IPv4 address "
                          f"({getattr(exc, 'strerror', None) or exc}); {allowed}") from None
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
            probe.bind((address, 0))  # any free port: can this machine listen on the address at all?
    except OSError as exc:
        raise ConfigError(f"{field}: {text!r}: cannot listen there ({exc.strerror or exc}); {allowed}") from None
    return text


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
    host = check_host(args.host)
    quiet = io.StringIO()
    try:
        with contextlib.redirect_stderr(quiet), contextlib.redirect_stdout(quiet):  # meshcat's port search
            bridge = _bridge_class()(zmq_url=args.zmq_url, host=host)
    except Exception as exc:  # noqa: BLE001  (meshcat raises a bare Exception when no port is free)
        raise ViewerError(f"the meshcat server cannot listen on {host}: {' '.join(str(exc).split())}") from None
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
    try:
        sys.exit(main())
    except HpfPinError as exc:
        print(f"hpf-pin: error: {exc}", file=sys.stderr)
        sys.exit(2)
