"""Screenshots of a viewer page (a meshcat URL or an exported HTML file) taken with
headless Chromium, which renders meshcat's WebGL in software.

Test tooling, not part of the package: used by the browser tests
(``tests/test_viz.py``) and ``bench/screenshot_viewer.py``. Needs a ``chromium``
(Debian package ``chromium``) or ``google-chrome`` executable on the PATH, or its path
in the environment variable ``HPF_PIN_CHROMIUM``.

Chromium runs the page in virtual time (``--virtual-time-budget``) and takes the
screenshot when the budget is spent. Virtual time waits for pending fetches, but not for
websocket messages: while the live page (``http://.../static/``) waits for the next
message of the scene, its virtual time runs ahead, many times faster than the clock.
When the scene holds large meshes (the UR5's COLLADA files are 6.6 MB of XML, each
parsed in about 0.3 s), the budget runs out after the first few, and the commands the
server replays after them (the arm comes first in its tree walk, then the surface, the
arrow, the background, the grid and the camera) are not applied: a budget of 120 s of
virtual time passed in about 2 s.
:func:`screenshot_scene` avoids that: it screenshots the server's scene as one
self-contained page (meshcat's ``get_scene``), whose commands are data-URL fetches that
virtual time does wait for, so the whole scene is drawn before the screenshot.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Optional

import numpy as np

from hpf_pin.errors import ViewerError

__all__ = ["find_chromium", "screenshot", "screenshot_scene", "read_png", "CHROMIUM_NAMES"]

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")


def find_chromium() -> Optional[str]:
    """Path of a Chromium executable, or None."""
    env = os.environ.get("HPF_PIN_CHROMIUM")
    if env:
        return env if Path(env).is_file() else shutil.which(env)
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(url: str, out: str | Path, size: tuple[int, int] = (900, 700), budget_ms: int = 8000,
               timeout: float = 120.0) -> Path:
    """Load ``url`` (http://... or a file path) in headless Chromium, let it run for
    ``budget_ms`` of virtual time, and save a PNG of ``size`` (width, height) [px] to ``out``.

    A live meshcat page gets its scene over a websocket, which virtual time does not wait
    for: use :func:`screenshot_scene` for a server whose scene holds large meshes."""
    exe = find_chromium()
    if exe is None:
        raise ViewerError(f"no Chromium found (tried {', '.join(CHROMIUM_NAMES)}); install Debian's chromium package")
    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    if "://" not in url:
        url = Path(url).resolve().as_uri()
    if out.exists():
        out.unlink()
    with tempfile.TemporaryDirectory(prefix="hpf_pin_chromium_") as profile:
        cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
               "--disable-background-networking", "--disable-component-update", "--disable-sync",
               "--hide-scrollbars", f"--virtual-time-budget={int(budget_ms)}", f"--screenshot={out}",
               f"--window-size={int(size[0])},{int(size[1])}", f"--user-data-dir={profile}", url]
        try:
            proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise ViewerError(f"Chromium took more than {timeout:g} s to screenshot {url}") from None
    if not out.is_file():
        tail = proc.stderr.decode(errors="replace").strip().splitlines()[-3:]
        raise ViewerError(f"Chromium wrote no screenshot of {url} (exit {proc.returncode}): {' | '.join(tail)}")
    return out


def screenshot_scene(zmq_url: str, out: str | Path, size: tuple[int, int] = (900, 700), budget_ms: int = 8000,
                     timeout: float = 120.0) -> Path:
    """Screenshot of everything the meshcat server at ``zmq_url`` holds, as a browser that
    opens its page shows it once the scene has arrived. The scene is taken from the server
    as one self-contained page (written to a temporary file), so that the screenshot
    does not depend on how fast the websocket delivers it (see the module docstring).

    ``budget_ms`` must cover loading the page: Chromium 156 never writes the screenshot
    when the budget ends before a large page (the UR5's is 10 MB) has loaded; 8000 does."""
    from hpf_pin.viz import open_viewer

    viewer = open_viewer(zmq_url)
    try:
        html = viewer.static_html()
    finally:
        viewer.close()
    with tempfile.TemporaryDirectory(prefix="hpf_pin_scene_") as tmp:
        page = Path(tmp) / "scene.html"
        page.write_text(html, encoding="utf-8")
        return screenshot(str(page), out, size=size, budget_ms=budget_ms, timeout=timeout)


def read_png(path: str | Path) -> np.ndarray:
    """An RGB image (height, width, 3) with values in [0, 1]."""
    import matplotlib.image

    img = matplotlib.image.imread(str(path))
    return np.asarray(img[..., :3], dtype=float)
