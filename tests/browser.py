"""Screenshots of a page or an HTML file in headless Chromium (Debian's /usr/bin/chromium).

Flags as in DESIGN.md (SwiftShader WebGL, no sandbox, no background
networking), a fresh temporary --user-data-dir per call that is removed
afterwards, and a --virtual-time-budget so the page has drawn before the shot.

    from tests.browser import screenshot
    png = screenshot("/tmp/view.html", width=800, height=600)   # -> Path of the PNG
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")

FLAGS = [
    "--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--no-first-run", "--hide-scrollbars", "--mute-audio",
]


def available():
    """True when the Chromium binary is there (the browser tests need it)."""
    return Path(CHROMIUM).is_file() and os.access(CHROMIUM, os.X_OK)


def screenshot(page, out_png=None, width=900, height=600, budget_ms=8000, timeout_s=90):
    """Render page (a file path or a URL) and return the path of the PNG screenshot.

    Raises RuntimeError with Chromium's stderr when no screenshot appears.
    """
    if not available():
        raise RuntimeError(f"{CHROMIUM} not found: the browser checks need Debian's chromium "
                           "(.ci/run installs it; set CHROMIUM=/path/to/chromium otherwise)")
    url = str(page)
    if "://" not in url:
        url = Path(page).resolve().as_uri()
    profile = tempfile.mkdtemp(prefix="kr5-chromium-")
    try:
        out_png = Path(out_png) if out_png else Path(profile) / "shot.png"
        out_png.parent.mkdir(parents=True, exist_ok=True)
        if out_png.exists():
            out_png.unlink()
        cmd = [CHROMIUM, *FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}",
               f"--virtual-time-budget={budget_ms}", f"--screenshot={out_png}", url]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout_s,
                              env=dict(os.environ, HOME=profile))
        if not out_png.is_file():
            raise RuntimeError(f"chromium wrote no screenshot of {url} (exit {proc.returncode}):\n"
                               f"{proc.stderr[-3000:]}")
        if str(out_png).startswith(profile):
            keep = Path(tempfile.mkdtemp(prefix="kr5-shot-")) / "shot.png"
            shutil.copyfile(out_png, keep)
            out_png = keep
        return out_png
    finally:
        shutil.rmtree(profile, ignore_errors=True)
