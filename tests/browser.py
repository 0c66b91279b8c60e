"""Screenshots of a page or an HTML file in headless Chromium (Debian's /usr/bin/chromium).

Flags as in DESIGN.md (SwiftShader WebGL, the page composited in software, no sandbox, no background
networking), a fresh temporary --user-data-dir per call that is removed
afterwards, and a --virtual-time-budget so the page has drawn before the shot.

    from tests.browser import screenshot
    png = screenshot("/tmp/view.html", width=800, height=600)   # -> Path of the PNG

and JupyterLab in a real Chromium, driven through the DevTools protocol:

    with jupyterlab_page(notebook_dir, "live.ipynb") as page:
        page.eval("window.jupyterapp.commands.execute('notebook:run-all-cells')")
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from kr5lib.page import _die_with_parent as die_with_parent   # a browser or server of a test dies with the test

CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")

FLAGS = [
    "--headless", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--no-first-run", "--hide-scrollbars", "--mute-audio",
    # the page composited in software rather than through SwiftShader's GL: a page of five 3D views
    # drawn once cost its GPU process 2.2 s of CPU against 10.9 s; a chapter's page 6.6 s against 14.6
    # s to load; JupyterLab's page about half (chapter 07 run in the lab, 4.9-5.5 s against 8.8-9.4 s)
    "--disable-gpu-compositing",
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
                              env=dict(os.environ, HOME=profile), preexec_fn=die_with_parent)
        if not out_png.is_file():
            raise RuntimeError(f"chromium wrote no screenshot of {url} (exit {proc.returncode}):\n"
                               f"{proc.stderr[-3000:]}")
        if str(out_png).startswith(profile):
            keep = Path(tempfile.mkdtemp(prefix="kr5-shot-")) / "shot.png"
            shutil.copyfile(out_png, keep)
            out_png = keep
        return out_png
    finally:
        remove_profile(profile)


def remove_profile(profile):
    """Remove a Chromium profile folder. Chromium's helper processes can still write into it for a
    moment after the browser exits, so the removal is repeated until the folder is gone (at most 5 s)."""
    for _ in range(50):
        shutil.rmtree(profile, ignore_errors=True)
        if not os.path.exists(profile):
            return
        time.sleep(0.1)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class DevTools:
    """A minimal Chrome DevTools client on one page target."""

    def __init__(self, port, timeout=30):
        import urllib.request

        import websocket

        deadline = time.monotonic() + timeout
        while True:
            try:
                targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json"))
                page = next(t for t in targets if t["type"] == "page")
                break
            except Exception:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        self.ws = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=timeout, suppress_origin=True)
        self.n = 0
        self.events = []        # what the page sent between replies (enabled domains' events)

    def call(self, method, **params):
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self.n:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def eval(self, expression, await_promise=True):
        r = self.call("Runtime.evaluate", expression=expression, awaitPromise=await_promise, returnByValue=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression[:80]}...: {r['exceptionDetails']}")
        return r["result"].get("value")

    def wait_for(self, expression, timeout=60, every=0.2):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.eval(expression):
                return True
            time.sleep(every)
        raise TimeoutError(expression)



def lab_command(port):
    """The command line `make lab` runs (its flags and root folder), for the given port."""
    import shlex

    root = Path(__file__).resolve().parents[1]
    out = subprocess.run(["make", "-s", "-n", "-C", str(root), "lab", f"PORT={port}"],
                         capture_output=True, text=True, check=True).stdout
    line = next(l for l in out.splitlines() if " lab " in l and "jupyter" in l)
    argv = shlex.split(line)
    argv[0] = str(root / argv[0]) if not os.path.isabs(argv[0]) else argv[0]
    return argv


class LabServer:
    """A running JupyterLab: url(path), api(path), the log it wrote (stdout and stderr), stop()."""

    def __init__(self, argv, work, token="kr5test"):
        import urllib.request

        self.work, self.token = Path(work), token
        self.port = int(next(a.split("=", 1)[1] for a in argv if a.startswith("--port=")))
        env = dict(os.environ)
        for var in ("JUPYTER_CONFIG_DIR", "JUPYTER_DATA_DIR", "JUPYTER_RUNTIME_DIR", "IPYTHONDIR", "MPLCONFIGDIR"):
            env[var] = str(self.work / var.lower())
            Path(env[var]).mkdir(parents=True, exist_ok=True)
        env["PYDEVD_DISABLE_FILE_VALIDATION"] = "1"
        self.log_path = self.work / "lab.log"
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen([*argv, f"--IdentityProvider.token={token}", "--LabApp.expose_app_in_browser=True"],
                                     env=env, stdout=self._log, stderr=subprocess.STDOUT, preexec_fn=die_with_parent)
        deadline = time.monotonic() + 90
        while True:
            try:
                urllib.request.urlopen(self.url("/api"))
                break
            except Exception:
                if self.proc.poll() is not None or time.monotonic() > deadline:
                    self.stop()
                    raise RuntimeError(f"JupyterLab did not start:\n{self.log()[-3000:]}")
                time.sleep(0.3)

    def url(self, path):
        sep = "&" if "?" in path else "?"
        return f"http://127.0.0.1:{self.port}{path}{sep}token={self.token}"

    def api(self, path):
        """GET /api/<path> as JSON."""
        import urllib.request

        return json.load(urllib.request.urlopen(self.url("/api/" + path.lstrip("/"))))

    def log(self):
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._log.close()


@contextlib.contextmanager
def jupyterlab_server(notebook_dir=None, argv=None):
    """JupyterLab as `make lab` starts it (argv=None: its very command line, on a free port), or
    on notebook_dir; its Jupyter state in a temporary folder removed on exit. Yields a LabServer."""
    work = Path(tempfile.mkdtemp(prefix="kr5-lab-"))
    if argv is None and notebook_dir is None:
        # make lab's command line, on a copy of the notebooks: a lab saves what it runs, and the
        # project's own notebooks must stay as committed (without outputs)
        root = Path(__file__).resolve().parents[1]
        copy = work / "project"
        for folder in ("notebooks", "exercises", "solutions", "docs"):
            shutil.copytree(root / folder, copy / folder)
        argv = [f"--ServerApp.root_dir={copy}" if a.startswith("--ServerApp.root_dir=") else a
                for a in lab_command(free_port())]
    elif argv is None:
        argv = [sys.executable, "-m", "jupyterlab", "--no-browser", "--allow-root", f"--port={free_port()}",
                "--ip=127.0.0.1", f"--notebook-dir={notebook_dir}"]
    server = None
    try:
        server = LabServer(argv, work)
        yield server
    finally:
        if server is not None:
            server.stop()
        shutil.rmtree(work, ignore_errors=True)


@contextlib.contextmanager
def chromium(url, width=1200, height=900):
    """Headless Chromium on url, driven through DevTools; stopped and its profile removed on exit."""
    if not available():
        raise RuntimeError(f"{CHROMIUM} not found: the browser checks need Debian's chromium")
    profile = tempfile.mkdtemp(prefix="kr5-chromium-")
    chrome = None
    try:
        dbg_port = free_port()
        chrome = subprocess.Popen([CHROMIUM, *FLAGS, f"--user-data-dir={profile}",
                                   f"--remote-debugging-port={dbg_port}", f"--window-size={width},{height}", url],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  env=dict(os.environ, HOME=profile), preexec_fn=die_with_parent)
        yield DevTools(dbg_port)
    finally:
        if chrome is not None:
            chrome.terminate()
            try:
                chrome.wait(15)
            except subprocess.TimeoutExpired:
                chrome.kill()
                chrome.wait()
        remove_profile(profile)


KERNEL_READY = ("!!(window.jupyterapp && window.jupyterapp.shell.currentWidget"
                " && window.jupyterapp.shell.currentWidget.sessionContext"
                " && window.jupyterapp.shell.currentWidget.sessionContext.session"
                " && window.jupyterapp.shell.currentWidget.sessionContext.session.kernel"
                " && window.jupyterapp.shell.currentWidget.sessionContext.session.kernel.connectionStatus === 'connected')")


KERNEL = "window.jupyterapp.shell.currentWidget.sessionContext.session.kernel"
# An empty request to the current notebook's kernel: answered after everything the page sent it before
# (the clicks', drags' and typed values' messages), and the idle that ends it comes after their outputs.
EMPTY_REQUEST = f"{KERNEL}.requestExecute({{code: '', silent: true, store_history: false}})"


def kernel_done(page):
    """Wait until the current notebook's kernel has handled everything the page sent it before."""
    page.eval(f"{EMPTY_REQUEST}.done.then(() => true)")


def wait_for_notebook(page, timeout=90):
    page.wait_for("!!(window.jupyterapp && document.querySelector('.jp-Notebook'))", timeout=timeout)
    page.wait_for(KERNEL_READY, timeout=timeout)


@contextlib.contextmanager
def jupyterlab_page(notebook_dir, notebook, width=1200, height=900):
    """JupyterLab on notebook_dir with `notebook` open in headless Chromium; yields a DevTools.

    Jupyter's state goes to a temporary folder; the server and the browser are stopped (and
    their folders removed) on exit. The page exposes window.jupyterapp.
    """
    with jupyterlab_server(notebook_dir) as server:
        with chromium(server.url(f"/lab/tree/{notebook}"), width, height) as page:
            wait_for_notebook(page)
            yield page


# --- the live slider path of kr5lib.viz.jog() in JupyterLab -----------------------------------

JOG_NOTEBOOK = {
    "cells": [{"cell_type": "code", "metadata": {}, "execution_count": None, "outputs": [],
               "source": "from kr5lib import viz\nview, box = viz.jog([0, -90, 90, 0, 0, 0])"}],
    "metadata": {"kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"}},
    "nbformat": 4, "nbformat_minor": 5,
}

# x of the column link's x axis in the scene of the first view shown in the current notebook: cos(A1)
# (A1 turns the column about z); the lab may hold other notebooks' views open in other tabs
A1_PROBE = ("(function(){var nb = window.jupyterapp.shell.currentWidget; if (!nb) return null;"
            " var p = [].concat.apply([], Object.values(window.kr5viewers || {}).map(function(v) { return v.panes; }))"
            ".filter(function(p) { return nb.node.contains(p.pane); })[0]; if (!p) return null;"
            " var o = p.viewer.scene_tree.find(['meshcat','kr5','column']).object;"
            " o.updateMatrixWorld(true); return o.matrixWorld.elements[0];})()")


def run_jog_notebook(page, timeout=90):
    """Run all cells of JOG_NOTEBOOK and wait for its view and its six sliders."""
    page.eval("window.jupyterapp.commands.execute('notebook:run-all-cells')")
    page.wait_for(f"{A1_PROBE} !== null", timeout=timeout)
    page.wait_for("document.querySelectorAll('.widget-slider').length >= 6", timeout=timeout)
    kernel_done(page)                                   # the cell has finished


def move_a1_and_wait(page, a1_deg, timeout_ms=10000):
    """Ask the kernel to move the A1 slider (what a drag does) and wait until the view's
    column has turned there; returns the milliseconds it took, or -1 if it never did."""
    import math

    expected = math.cos(math.radians(a1_deg))
    return page.eval(f"""(async function(){{
        var kernel = window.jupyterapp.shell.currentWidget.sessionContext.session.kernel;
        var t0 = performance.now();
        kernel.requestExecute({{code: "box.children[0].value = {a1_deg}", silent: true}});
        while (Math.abs({A1_PROBE} - ({expected})) > 1e-6) {{
            if (performance.now() - t0 > {timeout_ms}) return -1;
            await new Promise(r => setTimeout(r, 2));
        }}
        return performance.now() - t0; }})()""")
