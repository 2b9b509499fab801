"""Screenshots of a viewer page (a meshcat URL or an exported HTML file) taken with
headless Chromium, which renders meshcat's WebGL in software.

Used by the browser tests and ``bench/screenshot_viewer.py``. Needs a ``chromium``
(Debian package ``chromium``) or ``google-chrome`` executable on the PATH, or its path
in the environment variable ``HPF_PIN_CHROMIUM``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Optional

import numpy as np

from .errors import ViewerError

__all__ = ["find_chromium", "screenshot", "read_png", "CHROMIUM_NAMES"]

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
    ``budget_ms`` of virtual time, and save a PNG of ``size`` (width, height) [px] to ``out``."""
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


def read_png(path: str | Path) -> np.ndarray:
    """An RGB image (height, width, 3) with values in [0, 1]."""
    import matplotlib.image

    img = matplotlib.image.imread(str(path))
    return np.asarray(img[..., :3], dtype=float)
