"""Screenshots of meshcat pages in headless Chromium (Debian's ``chromium``), for visual checks.

The flags are the ones this workplace's Chromium needs headless: no sandbox (root), no GPU (SwiftShader
renders WebGL), no background networking (the network is closed).
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

from harpy_wbc.errors import HarpyError

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--hide-scrollbars")
INSTALL_HINT = "install Debian's Chromium: apt-get install chromium"


def chromium_path() -> str | None:
    """The Chromium binary, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


def screenshot(page: str | Path, png: str | Path, width: int = 800, height: int = 600, wait_ms: int = 2500,
               moment: float | None = None) -> Path:
    """Render ``page`` (a local HTML file) at ``width`` x ``height`` and save a PNG; a replay's ``moment`` (s) stops
    its animation there."""
    exe = chromium_path()
    if exe is None:
        raise HarpyError(f"no Chromium found for the screenshot: {INSTALL_HINT}")
    png = Path(png).resolve()
    with tempfile.TemporaryDirectory() as profile:
        cmd = [exe, *FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}",
               f"--virtual-time-budget={wait_ms}", f"--screenshot={png}", Path(page).resolve().as_uri() + ("" if moment is None else f"#t={moment}")]
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if not png.is_file():
        raise HarpyError(f"Chromium wrote no screenshot of {page} (exit {done.returncode}): {done.stderr[-500:]}")
    return png
