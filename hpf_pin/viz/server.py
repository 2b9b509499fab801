"""The meshcat server the viewer draws into, and the client that draws.

:func:`start_server` starts :mod:`hpf_pin.viz.meshcat_server` as a subprocess (web page
and ZeroMQ commands on 127.0.0.1 only); :func:`open_viewer` starts one, or connects to
the one at a ZeroMQ URL, and returns a :class:`Viewer`. meshcat is imported inside the
functions only.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import select
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Optional

from ..errors import ViewerError

__all__ = ["MeshcatServer", "Viewer", "start_server", "open_viewer", "import_meshcat"]

_REPLY_TIMEOUT_MS = 10000  # a meshcat server that does not answer within this is gone


def import_meshcat():
    """The meshcat module (with meshcat.geometry); ViewerError when it is not installed."""
    try:
        import meshcat  # noqa: F401
        import meshcat.geometry  # noqa: F401
    except ImportError as exc:  # pragma: no cover - meshcat is a dependency
        raise ViewerError(f"the viewer needs meshcat (pip install meshcat): {exc}") from None
    return meshcat


@dataclass
class MeshcatServer:
    """A meshcat server subprocess (see :mod:`hpf_pin.viz.meshcat_server`)."""

    process: subprocess.Popen
    zmq_url: str
    web_url: str

    def close(self) -> None:
        """Stop the server (idempotent)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        for stream in (self.process.stdout, self.process.stderr):
            if stream is not None:
                stream.close()


def start_server(host: str = "127.0.0.1", timeout: float = 30.0) -> MeshcatServer:
    """Start a meshcat server on ``host``: web page on the first free port from 7000,
    ZeroMQ commands on the first free port from 6000. ``timeout`` in s."""
    cmd = [sys.executable, "-u", "-m", "hpf_pin.viz.meshcat_server", "--host", host, "--parent-pid", str(os.getpid())]
    # its own session, so that Ctrl-C in the terminal stops the run, not the viewer
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, start_new_session=True)
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    buf = b""
    try:
        while len(urls) < 2:
            left = deadline - time.monotonic()
            if left <= 0:
                raise ViewerError(f"the meshcat server did not start within {timeout:g} s")
            ready, _, _ = select.select([proc.stdout], [], [], min(left, 0.2))
            if ready:
                chunk = os.read(proc.stdout.fileno(), 4096)
                if not chunk:
                    raise ViewerError(f"the meshcat server exited at start (exit code {proc.wait()})")
                buf += chunk
                *lines, buf = buf.split(b"\n")
                for line in lines:
                    key, _, value = line.decode(errors="replace").strip().partition("=")
                    if key in ("zmq_url", "web_url"):
                        urls[key] = value
            elif proc.poll() is not None:
                raise ViewerError(f"the meshcat server exited at start (exit code {proc.returncode})")
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    server = MeshcatServer(proc, urls["zmq_url"], urls["web_url"])
    atexit.register(server.close)
    return server


def _check_server(zmq_url: str, timeout_ms: int = 3000) -> str:
    """The web URL of the meshcat server at ``zmq_url``; ViewerError if none answers."""
    import zmq

    ctx = zmq.Context.instance()
    sock = ctx.socket(zmq.REQ)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.RCVTIMEO, timeout_ms)
    try:
        sock.connect(zmq_url)
        sock.send(b"url")
        return sock.recv().decode("utf-8")
    except zmq.Again:
        raise ViewerError(f"no meshcat server answers at {zmq_url} (waited {timeout_ms / 1000:g} s)") from None
    except zmq.ZMQError as exc:
        raise ViewerError(f"cannot reach a meshcat server at {zmq_url!r}: {exc}") from None
    finally:
        sock.close()


@dataclass
class Viewer:
    """A meshcat client, and the server it started (None when it connected to one)."""

    vis: object  # meshcat.Visualizer
    server: Optional[MeshcatServer]

    @property
    def url(self) -> str:
        return self.vis.url()

    def wait_for_browser(self) -> None:
        """Block until a browser has the viewer page open."""
        import zmq

        sock = self.vis.window.zmq_socket
        sock.setsockopt(zmq.RCVTIMEO, -1)
        try:
            self.vis.wait()
        finally:
            sock.setsockopt(zmq.RCVTIMEO, _REPLY_TIMEOUT_MS)

    def static_html(self) -> str:
        """The current scene (and its animation) as one self-contained HTML page."""
        return self.vis.static_html()

    def close(self) -> None:
        try:
            self.vis.window.zmq_socket.close(linger=0)
        except Exception:  # the socket may already be unusable
            pass
        if self.server is not None:
            self.server.close()


def open_viewer(zmq_url: Optional[str] = None) -> Viewer:
    """Start a meshcat server (or connect to the one at ``zmq_url``) and a client of it."""
    meshcat = import_meshcat()
    import zmq

    server = None
    if zmq_url is None:
        server = start_server()
        zmq_url = server.zmq_url
    else:
        _check_server(zmq_url)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL itself
            vis = meshcat.Visualizer(zmq_url=zmq_url)
        vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, _REPLY_TIMEOUT_MS)
        vis.window.zmq_socket.setsockopt(zmq.LINGER, 0)
    except BaseException:
        if server is not None:
            server.close()
        raise
    return Viewer(vis, server)
