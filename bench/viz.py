"""Benchmarks of kr5lib.viz: sizes of views, build times, and the live slider round trip in JupyterLab.

    .venv/bin/python bench/viz.py            # everything (about 30 s: starts JupyterLab and Chromium)
    .venv/bin/python bench/viz.py --quick    # sizes and build times only

The live figure is measured in a real JupyterLab driven through Chromium's DevTools protocol:
a notebook shows `viz.jog()`, then the page asks the kernel to move the A1 slider (the same
callback a drag runs) and waits until the robot in the view has turned; the time from the
request to the redraw is printed for a series of moves.
"""
import json
import os
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from kr5lib import kuka, model, viz  # noqa: E402
from tests import browser  # noqa: E402


def timed(fn, repeat=20):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def sizes_and_times():
    home = viz.View().robot()
    pose = kuka.forward([20, -70, 100, 30, 40, 60])
    eight = viz.solutions(kuka.inverse_batch(pose[None])[0], target_pose_mm=pose, display=False)
    t = np.linspace(0, 10, 1001)
    q = kuka.HOME + np.outer(np.sin(t / 10 * np.pi), [120, 30, -40, 200, 90, 300])
    anim = viz.View().robot().animate(t, q)
    script = len(viz.viewer_script().encode())
    print("static views (HTML bytes; the viewer script is added once per notebook page)")
    print(f"  meshcat viewer script          {script / 1e3:8.0f} kB")
    for name, v in [("one robot", home), ("8 IK solutions (seed Fig. 2.1)", eight),
                    ("10 s animation, 25 frames/s", anim)]:
        print(f"  {name:30s} {v.size_bytes() / 1e3:8.0f} kB   standalone page {v.size_bytes(True) / 1e3:6.0f} kB")
    stl = sum((model.MESH_DIR / f"{link}.stl").stat().st_size for link in model.LINK_NAMES)
    print(f"  link meshes (7 STL files)      {stl / 1e3:8.0f} kB")
    print("build times (best of 20)")
    print(f"  View().robot()                 {timed(lambda: viz.View().robot()) * 1e3:8.2f} ms")
    print(f"  set_axes (one slider move)     {timed(lambda: home.set_axes([10, -80, 100, 0, 20, 0]), 200) * 1e6:8.1f} us")
    print(f"  html() of one robot            {timed(lambda: home.html()) * 1e3:8.2f} ms")
    print(f"  animate 1001 samples           {timed(lambda: viz.View().robot().animate(t, q), 5) * 1e3:8.2f} ms")
    print(f"  link_frames, 1000 axes sets    {timed(lambda: model.link_frames(q)) * 1e3:8.2f} ms")


# --- JupyterLab through the DevTools protocol ---------------------------------------------------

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
        self.ws = websocket.create_connection(page["webSocketDebuggerUrl"], timeout=timeout)
        self.n = 0

    def call(self, method, **params):
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self.n:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})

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


LIVE_NOTEBOOK = {
    "cells": [{"cell_type": "code", "metadata": {}, "execution_count": None, "outputs": [],
               "source": "from kr5lib import viz\nview, box = viz.jog([0, -90, 90, 0, 0, 0])"}],
    "metadata": {"kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"}},
    "nbformat": 4, "nbformat_minor": 5,
}

# The A1 link's world matrix element that changes when A1 turns (x of its x axis: cos A1).
_A1_PROBE = ("(function(){var v = Object.values(window.kr5viewers || {})[0]; if (!v) return null;"
             " var o = v.viewer.scene_tree.find(['meshcat','kr5','column']).object;"
             " o.updateMatrixWorld(true); return o.matrixWorld.elements[0];})()")


def live_round_trip(moves=12, screenshot=None):
    """Start JupyterLab and Chromium, show viz.jog(), and time slider moves to redraws."""
    work = Path(tempfile.mkdtemp(prefix="kr5-lab-"))
    env = dict(os.environ)
    for var in ("JUPYTER_CONFIG_DIR", "JUPYTER_DATA_DIR", "JUPYTER_RUNTIME_DIR", "IPYTHONDIR", "MPLCONFIGDIR"):
        env[var] = str(work / var.lower())
        Path(env[var]).mkdir(parents=True)
    (work / "nb").mkdir()
    (work / "nb" / "live.ipynb").write_text(json.dumps(LIVE_NOTEBOOK))
    lab_port, dbg_port, token = free_port(), free_port(), "kr5bench"
    lab = subprocess.Popen([sys.executable, "-m", "jupyterlab", "--no-browser", "--allow-root",
                            f"--port={lab_port}", "--ip=127.0.0.1", f"--IdentityProvider.token={token}",
                            f"--notebook-dir={work / 'nb'}", "--LabApp.expose_app_in_browser=True",
                            "--LabApp.news_url=", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate"],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    profile = tempfile.mkdtemp(prefix="kr5-chromium-")
    chrome = None
    try:
        url = f"http://127.0.0.1:{lab_port}/lab/tree/live.ipynb?token={token}"
        import urllib.request
        deadline = time.monotonic() + 60
        while True:
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{lab_port}/api?token={token}")
                break
            except Exception:
                if time.monotonic() > deadline:
                    raise RuntimeError("JupyterLab did not start")
                time.sleep(0.3)
        chrome = subprocess.Popen([browser.CHROMIUM, *browser.FLAGS, f"--user-data-dir={profile}",
                                   f"--remote-debugging-port={dbg_port}", "--window-size=1200,900", url],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=dict(os.environ, HOME=profile))
        dt = DevTools(dbg_port)
        dt.wait_for("!!(window.jupyterapp && document.querySelector('.jp-Notebook'))", timeout=90)
        dt.wait_for("!!(window.jupyterapp.shell.currentWidget && window.jupyterapp.shell.currentWidget.sessionContext"
                    " && window.jupyterapp.shell.currentWidget.sessionContext.session"
                    " && window.jupyterapp.shell.currentWidget.sessionContext.session.kernel)", timeout=90)
        dt.eval("window.jupyterapp.commands.execute('notebook:run-all-cells')")
        dt.wait_for(f"{_A1_PROBE} !== null", timeout=90)
        dt.wait_for("document.querySelectorAll('.widget-slider').length >= 6", timeout=60)
        time.sleep(1.0)
        latencies = []
        for k in range(moves):
            a1 = 10.0 + 10.0 * k
            expected = float(np.cos(np.radians(-a1)))   # column's x axis: A1 turns about -z (KUKA signs)
            ms = dt.eval(f"""(async function(){{
                var kernel = window.jupyterapp.shell.currentWidget.sessionContext.session.kernel;
                var t0 = performance.now();
                kernel.requestExecute({{code: "box.children[0].value = {a1}", silent: true}});
                while (Math.abs({_A1_PROBE} - ({expected})) > 1e-6) {{
                    if (performance.now() - t0 > 10000) return -1;
                    await new Promise(r => setTimeout(r, 2));
                }}
                return performance.now() - t0; }})()""")
            latencies.append(ms)
        if screenshot:
            shot = dt.call("Page.captureScreenshot", format="png")
            import base64
            Path(screenshot).write_bytes(base64.b64decode(shot["data"]))
        return latencies
    finally:
        if chrome is not None:
            chrome.terminate()
            try:
                chrome.wait(10)
            except subprocess.TimeoutExpired:
                chrome.kill()
        lab.terminate()
        try:
            lab.wait(15)
        except subprocess.TimeoutExpired:
            lab.kill()
        shutil.rmtree(profile, ignore_errors=True)
        shutil.rmtree(work, ignore_errors=True)


def main():
    sizes_and_times()
    if "--quick" in sys.argv:
        return
    shot = os.environ.get("KR5_BENCH_SHOT")
    lat = live_round_trip(screenshot=shot)
    ok = [x for x in lat if x >= 0]
    print("live slider move -> redraw in JupyterLab (kernel request to the view's new transform)")
    if ok:
        print(f"  {len(ok)} moves: median {statistics.median(ok):.0f} ms, max {max(ok):.0f} ms")
    if len(ok) < len(lat):
        print(f"  {len(lat) - len(ok)} moves never reached the view within 10 s")


if __name__ == "__main__":
    main()
