"""The static site (python -m kr5lib.site): pages that show their plots and 3D views with no kernel.

The site is built for a chapter with 3D views and a page of formulas, then opened in headless
Chromium through its DevTools protocol: every view must start its viewer, draw into a WebGL canvas
and show the robot (orange pixels in a screenshot of the view), with no script error on the page
and nothing fetched from the network; every formula must be typeset by MathJax (no raw TeX left).
The pages are served over http on 127.0.0.1 from the test (a page opened from the disk may not
load MathJax's web fonts, which leaves MathJax minutes of waiting); tests/test_every_view.py checks
every chapter's page so.
"""
import base64
import contextlib
import functools
import http.server
import io
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import browser as browser_helpers  # tests/browser.py (the fixture below is named browser)
from nbenv import notebook_env

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM, FLAGS = browser_helpers.CHROMIUM, browser_helpers.FLAGS     # one set of flags for every browser check
PAGES = ["00_introduction"]        # every chapter's views and formulas: tests/test_every_view.py

pytestmark = pytest.mark.browser



FORMULAS = "every_formula"


def _formula_notebook(path: Path) -> None:
    """The markdown cells of the solutions of the two chapters richest in formulas (05, 10), and a sympy
    output, in one notebook (the chapters' own pages are checked in tests/test_every_view.py)."""
    import nbformat
    from nbformat.v4 import new_code_cell, new_notebook

    cells = []
    for nb_path in [ROOT / "solutions" / f for f in ("05_velocity_kinematics.ipynb", "10_dynamics.ipynb")]:
        cells += [c for c in nbformat.read(nb_path, as_version=4).cells if c.cell_type == "markdown"]
    for c in cells:
        c.pop("attachments", None)
    cells.append(new_code_cell("import sympy as sp\nt = sp.symbols('theta')\nsp.Matrix([[sp.cos(t), -sp.sin(t)], [sp.sqrt(2), t**2 / 2]])"))
    nbformat.write(new_notebook(cells=cells), path)


@pytest.fixture(scope="module")
def site():
    tmp = Path(tempfile.mkdtemp(prefix="kr5-site-test-"))
    out = tmp / "site"
    _formula_notebook(tmp / f"{FORMULAS}.ipynb")
    nbs = [str(ROOT / "notebooks" / f"{p}.ipynb") for p in PAGES] + [str(tmp / f"{FORMULAS}.ipynb")]
    proc = subprocess.run([sys.executable, "-m", "kr5lib.site", str(out), "--notebooks", *nbs],
                          cwd=tmp, env=notebook_env(tmp / "state"), capture_output=True, text=True, timeout=300)
    yield proc, out
    shutil.rmtree(tmp, ignore_errors=True)


class Page:
    """One headless Chromium with one page, driven through the DevTools protocol."""

    def __init__(self, width=1100, height=900):
        self.profile = tempfile.mkdtemp(prefix="kr5-chromium-")
        self.proc = subprocess.Popen(
            [CHROMIUM, *FLAGS, f"--user-data-dir={self.profile}", f"--window-size={width},{height}",
             "--remote-debugging-port=0", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
            env=dict(os.environ, HOME=self.profile), preexec_fn=browser_helpers.die_with_parent)
        port_file = Path(self.profile) / "DevToolsActivePort"
        deadline = time.monotonic() + 30
        while not (port_file.exists() and port_file.read_text().strip()):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                self.close()
                raise RuntimeError("chromium did not open its DevTools port")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        self.devtools = browser_helpers.DevTools(port, timeout=60)
        self.events = self.devtools.events
        self.local = None              # the origin of the test's own server (serve()): not the network
        for domain in ("Page", "Runtime", "Network", "Log"):
            self.call(f"{domain}.enable")

    def call(self, method, **params):
        return self.devtools.call(method, **params)

    def evaluate(self, js):
        return self.devtools.eval(js)

    def open(self, url, settle_s=2.0):
        self.call("Page.navigate", url=url)
        deadline = time.monotonic() + 60
        while self.evaluate("document.readyState") != "complete":
            if time.monotonic() > deadline:
                raise RuntimeError(f"{url} did not load")
            time.sleep(0.2)
        time.sleep(settle_s)

    def screenshot(self, clip):
        data = self.call("Page.captureScreenshot", format="png", clip=dict(clip, scale=1),
                         captureBeyondViewport=True)["data"]
        return Image.open(io.BytesIO(base64.b64decode(data))).convert("RGB")

    def problems(self):
        """Script errors and requests to the network seen so far."""
        out = []
        for e in self.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.exceptionThrown":
                out.append("exception: " + json.dumps(p.get("exceptionDetails", {}))[:500])
            elif m == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                entry = p["entry"]
                # MathJax probes whether web fonts load with a font at about:blank; a page from the disk refuses it
                if entry.get("url") == "about:blank" or "font at 'about:blank'" in entry.get("text", ""):
                    continue
                # a browser asks a server for /favicon.ico on its own; the site has none
                if self.local and entry.get("url") == self.local + "/favicon.ico":
                    continue
                # MathJax asks for its TeX font of the AMS symbols, which jupyter-server-mathjax does not
                # ship (STIX-Web only), and typesets them with STIX-Web (the formula checks hold that)
                if "/assets/mathjax/fonts/HTML-CSS/TeX/" in entry.get("url", ""):
                    continue
                out.append("console: " + entry.get("text", "")[:300] + (f" ({entry['url']})" if entry.get("url") else ""))
            elif m == "Network.requestWillBeSent":
                url = p.get("request", {}).get("url", "")
                if re.match(r"https?://", url) and not (self.local and url.startswith(self.local + "/")):
                    out.append("network request: " + url)
        return out

    def close(self):
        try:
            self.devtools.ws.close()
        except Exception:
            pass
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)        # the session we started, nothing else
        self.proc.wait(timeout=10)
        browser_helpers.remove_profile(self.profile)


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@contextlib.contextmanager
def serve(folder: Path):
    """The folder over http on 127.0.0.1 (a free port), for the length of the block: its base URL."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(folder)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()
        thread.join(timeout=10)


# After MathJax's first typesetting of the page ("End" of its start-up) and with its queue empty: the text
# of every markdown cell and LaTeX output, code and MathJax's own scripts taken out, searched for TeX:
# a backslash (\frac, \( ...), $$ or a $...$ pair.
_UNTYPESET = """(function(){
    var out = [], n = 0;
    document.querySelectorAll('.jp-RenderedMarkdown, .jp-RenderedLatex').forEach(function(el){
        var c = el.cloneNode(true);
        c.querySelectorAll('code, pre, script').forEach(function(x){ x.remove(); });
        document.body.appendChild(c); var t = c.innerText; c.remove(); n += 1;
        var k = t.search(/\\\\|\\$[^$\\n]*\\$/);
        if (k >= 0) out.push(t.slice(Math.max(0, k - 60), k + 60));
    });
    return {n: n, raw: out.slice(0, 10), typeset: document.querySelectorAll('.MathJax, .MathJax_Display').length,
            errors: document.querySelectorAll('.MathJax_Error, [data-mjx-error], merror, .noError').length};
})()"""


def untypeset(page, timeout_s=240):
    """On the page open in `page`: wait for MathJax to typeset it, then {n: markdown and LaTeX outputs
    read, raw: up to 10 places with TeX left in the text, typeset: formulas typeset, errors: TeX errors}."""
    page.evaluate("window.MathJax && MathJax.Hub && MathJax.Hub.Register.StartupHook('End', "
                  "function(){ window.kr5TypesetDone = true; }), true")
    deadline = time.monotonic() + timeout_s
    while not page.evaluate("!!(window.kr5TypesetDone && MathJax.Hub.queue.pending === 0)"):
        assert time.monotonic() < deadline, "MathJax did not finish typesetting (is MathJax on the page?)"
        time.sleep(0.25)
    return page.evaluate(_UNTYPESET)


@pytest.fixture(scope="module")
def browser():
    if not (Path(CHROMIUM).is_file() and os.access(CHROMIUM, os.X_OK)):
        pytest.fail(f"{CHROMIUM} is missing: install Debian's chromium (the browser checks need it)")
    page = Page()
    yield page
    page.close()


def test_the_site_builds_every_page_and_an_index(site):
    proc, out = site
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert "without encryption" not in proc.stdout + proc.stderr
    index = (out / "index.html").read_text()
    for p in PAGES:
        assert (out / f"{p}.html").is_file()
        assert f'href="{p}.html"' in index


def test_pages_fetch_nothing_from_the_network(site):
    _, out = site
    for p in PAGES:
        text = (out / f"{p}.html").read_text()
        assert not re.findall(r'<script[^>]+src="https?://', text)
        assert not re.findall(r'<link[^>]+href="https?://', text)


def test_plots_are_embedded_as_images(site):
    _, out = site
    text = (out / "00_introduction.html").read_text()
    assert len(re.findall(r'<img[^>]+src="data:image/png;base64,', text)) >= 2


def test_mathjax_is_shipped_with_the_site(site):
    _, out = site
    text = (out / f"{FORMULAS}.html").read_text()
    assert 'src="assets/mathjax/MathJax.js?config=' in text
    assert (out / "assets" / "mathjax" / "MathJax.js").is_file()


def test_every_formula_is_typeset_in_chromium(site, browser):
    """No raw TeX (a backslash, $$, $...$) is left in the rendered text of any markdown cell or sympy output."""
    _, out = site
    browser.events.clear()
    with serve(out) as base:
        browser.local = base
        browser.open(f"{base}/{FORMULAS}.html", settle_s=0.5)
        found = untypeset(browser)
    assert found["n"] >= 10 and found["typeset"] >= 40, found       # the solutions' 12 cells, 56 formulas
    assert found["raw"] == [] and found["errors"] == 0, found
    assert [p for p in browser.problems() if "network request" in p] == []


def test_a_formula_left_untypeset_is_found(site, browser):
    """The check above fails on a page whose formulas MathJax has not typeset: here a markdown cell of
    the page marked for MathJax to leave alone, and a TeX error."""
    _, out = site
    text = (out / f"{FORMULAS}.html").read_text(encoding="utf-8")
    at = text.index('<div class="jp-RenderedHTMLCommon jp-RenderedMarkdown')
    broken = ('<div class="jp-RenderedHTMLCommon jp-RenderedMarkdown tex2jax_ignore"><p>raw: '
              '$\\dot q = J^{-1} v$ and \\(\\frac{a}{b}\\)</p></div>'
              '<div class="jp-RenderedHTMLCommon jp-RenderedMarkdown"><p>error: $x^{2$</p></div>')
    (out / "broken.html").write_text(text[:at] + broken + text[at:], encoding="utf-8")
    with serve(out) as base:
        browser.local = base
        browser.open(f"{base}/broken.html", settle_s=0.5)
        found = untypeset(browser)
    assert any("\\dot q" in r for r in found["raw"]) and any("\\frac{a}{b}" in r for r in found["raw"]), found
    assert found["errors"] >= 1, found


# The k-th view's viewer (kr5lib.page keeps each view's panes in window.kr5viewers), or null; with
# pause, every animation playing on the page paused first (meshcat's own pause).
_VIEWER_OF = """function(k, pause){ var pane = document.querySelectorAll('.kr5-view')[k].firstElementChild, found = null;
    Object.keys(window.kr5viewers || {}).forEach(function(id){ window.kr5viewers[id].panes.forEach(function(p){
        if (pause && p.viewer.animator.playing) { p.viewer.animator.pause(); }
        if (p.pane === pane) { found = p.viewer; } }); });
    return found; }"""

# The k-th view's viewer on the page (null until it has started): the frames it has drawn (three.js
# counts them), whether a frame is due (needs_render), its animation's time (the furthest of its clips),
# its length, whether it plays and the time meshcat last showed it at (at its length once it has played
# to its end). With pause=true every animation playing on the page is paused first (meshcat's own
# pause): a page waits for frames of its views, and an animation drawing every frame of a heavy scene
# in software delays them by seconds. With to_end=s, the view's animation, if it plays, is taken to s
# seconds before its end (meshcat's seek), from where it plays to its end by itself.
_VIEWER_STATE = """(function(k, pause, to_end){
    var found = (__VIEWER_OF__)(k, pause);
    if (!found) { return null; }
    var a = found.animator;
    if (to_end !== null && a.playing && a.time < a.duration - to_end) { a.seek(a.duration - to_end); }
    return {frames: found.renderer.info.render.frame, due: !!found.needs_render, playing: a.playing,
            time: a.actions.reduce(function(m, x) { return Math.max(m, x.time); }, 0), duration: a.duration,
            shown_at: a.time};
})(%d, %s, %s)""".replace("__VIEWER_OF__", _VIEWER_OF)


def viewer_state(page, k, pause=False, to_end=None):
    return page.evaluate(_VIEWER_STATE % (k, "true" if pause else "false", "null" if to_end is None else float(to_end)))


def has_drawn(state):
    """Has the viewer drawn its scene with nothing left to draw? meshcat draws once when it is made,
    before the view's commands: a second frame is the scene's (a view draws only in sight)."""
    return bool(state) and state["frames"] >= 2 and not state["due"]


def wait_drawn(page, k, timeout_s=30, pause=True):
    """Wait until the k-th view has drawn its scene (pause: every animation on the page paused,
    see _VIEWER_STATE); its last state. A view that never draws is left for the caller's check."""
    deadline = time.monotonic() + timeout_s
    state = viewer_state(page, k, pause)
    while not has_drawn(state) and time.monotonic() < deadline:
        time.sleep(0.05)
        state = viewer_state(page, k, pause)
    return state


# The k-th view's canvas as its viewer draws it, drawn and read in one task (the WebGL drawing buffer
# lasts until the task ends): no screenshot of the page, whose compositing and re-raster cost more
# than the frame. The frame it kept (_KEEP_FRAMES) when that is its last and nothing is due, else a
# frame drawn now. With it what a screenshot would also show: the canvas laid out at its pane's size
# and in sight, not covered (the element at its centre is the canvas). null before the viewer starts.
_CANVAS = """(function(k){
    var pane = document.querySelectorAll('.kr5-view')[k].firstElementChild, found = (__VIEWER_OF__)(k, false);
    if (!found) { return null; }
    var canvas = found.renderer.domElement, r = canvas.getBoundingClientRect(), p = pane.getBoundingClientRect();
    var top = document.elementFromPoint(r.left + r.width / 2, r.top + r.height / 2), kept = found.kr5Kept;
    if (!(kept && kept.frame === found.renderer.info.render.frame && !found.needs_render)) {
        found.render(); kept = found.kr5Keeps ? found.kr5Kept : {png: canvas.toDataURL('image/png')}; }
    return {png: kept.png, css: [r.width, r.height], pane: [p.width, p.height],
            buffer: [canvas.width, canvas.height], ratio: window.devicePixelRatio, on_top: top === canvas};
})(%d)""".replace("__VIEWER_OF__", _VIEWER_OF)

# Every viewer on the page keeps the picture of each frame it draws from now on (read in the task that
# draws it), for _CANVAS: the frame a view draws when it comes into sight is read as it is drawn, not
# drawn a second time to be read (a heavy scene's frame costs SwiftShader up to 1.5 s).
_KEEP_FRAMES = """(function(){ Object.keys(window.kr5viewers || {}).forEach(function(id){
    window.kr5viewers[id].panes.forEach(function(p){ var v = p.viewer;
        if (v.kr5Keeps) { return; }
        var render = v.render.bind(v); v.kr5Keeps = true;
        v.render = function(){ render(); v.kr5Kept = {frame: v.renderer.info.render.frame,
                                                      png: v.renderer.domElement.toDataURL('image/png')}; }; }); });
    return true; })()"""


def keep_frames(page):
    page.evaluate(_KEEP_FRAMES)


def canvas_image(page, k):
    """(RGB image of the k-th view's canvas, or None, [what is wrong with its place on the page])."""
    c = page.evaluate(_CANVAS % k)
    if c is None:
        return None, ["its viewer has not started"]
    wrong = []
    if not c["on_top"]:
        wrong.append("the canvas is covered or out of sight (elementFromPoint at its centre is not the canvas)")
    if min(c["css"]) < 10 or any(abs(a - b) > 1 for a, b in zip(c["css"], c["pane"])):
        wrong.append(f"the canvas is {c['css']} px on the page, its pane {c['pane']}")
    if any(abs(b - a * c["ratio"]) > 1 for a, b in zip(c["css"], c["buffer"])):
        wrong.append(f"the canvas draws {c['buffer']} px for {c['css']} px on the page")
    img = Image.open(io.BytesIO(base64.b64decode(c["png"].split(",", 1)[1]))).convert("RGB")
    return img, wrong


def _views(page):
    return page.evaluate("""Array.from(document.querySelectorAll('.kr5-view')).map(function(v){
        v.scrollIntoView(); var r = v.getBoundingClientRect(); var inner = v.querySelector('[data-kr5]');
        return {on: !!inner && inner.getAttribute('data-kr5') === 'on', canvas: !!v.querySelector('canvas'),
                x: r.left + window.scrollX, y: r.top + window.scrollY, w: r.width, h: r.height}; })""")


def _robot_pixels(img):
    """(pixels of a strong colour, distinct colours): the robot is coloured, floor and sky are grey."""
    a = np.asarray(img).astype(int)
    saturated = (a.max(axis=-1) - a.min(axis=-1)) > 80
    return int(saturated.sum()), len(np.unique(a.reshape(-1, 3), axis=0))


@pytest.mark.parametrize("name", PAGES)
def test_every_3d_view_renders_the_robot_without_a_kernel(site, browser, name, tmp_path):
    _, out = site
    browser.events.clear()
    browser.local = None
    browser.open((out / f"{name}.html").resolve().as_uri(), settle_s=0.0)
    deadline = time.monotonic() + 60
    while not all(v["on"] for v in _views(browser)) and time.monotonic() < deadline:
        time.sleep(0.1)
    views = _views(browser)
    assert views, f"{name}: no 3D view on the page"
    for k, v in enumerate(views):
        assert v["on"] and v["canvas"], f"{name}: view {k} did not start its viewer: {v}"
        browser.evaluate(f"document.querySelectorAll('.kr5-view')[{k}].scrollIntoView()")
        wait_drawn(browser, k)       # (its animation paused where it is; a view that never draws is blank below)
        img = browser.screenshot({"x": v["x"], "y": v["y"], "width": v["w"], "height": v["h"]})
        img.save(tmp_path / f"{name}_view{k}.png")
        robot, colours = _robot_pixels(img)
        assert colours > 50, f"{name}: view {k} is blank ({colours} colours); see {tmp_path}"
        assert robot > 2000, f"{name}: view {k} shows no robot ({robot} coloured pixels); see {tmp_path}"
    assert browser.problems() == [], f"{name}: {browser.problems()}"


def _pane_shot(page, k):
    at = page.evaluate(f"""(function(){{ var r = document.querySelectorAll('.kr5-view')[{k}].getBoundingClientRect();
        return {{x: r.left + window.scrollX, y: r.top + window.scrollY, w: r.width, h: r.height}}; }})()""")
    return np.asarray(page.screenshot({"x": at["x"], "y": at["y"], "width": at["w"], "height": at["h"]})).astype(int)


def test_an_animation_plays_when_it_comes_into_sight_and_a_view_out_of_sight_draws_nothing(browser, tmp_path):
    """A page with a view of play=False at the top and an animation below the fold (900 px window): the
    animation neither advances nor draws until it is scrolled into sight, then plays from its start
    (its pixels change); out of sight again it stops drawing and stands; the play=False view never plays."""
    from kr5lib import viz
    from kr5lib.viz import HOME_DEG

    t = np.linspace(0.0, 20.0, 201)      # long enough not to end while the test watches it, on a loaded machine
    q = HOME_DEG + np.array([-140.0, 0, 0, 0, 0, 0]) + np.outer(t / 20.0, [280.0, -30.0, 40.0, 0.0, 60.0, 0.0])
    still = viz.View(height=400).robot(HOME_DEG).animate(t, q, trace=False, play=False)
    moving = viz.View(height=400).robot(HOME_DEG).animate(t, q, trace=False)
    page = ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"></head><body style=\"margin:0\">\n"
            + still.html(script=True) + '\n<div style="height:2000px"></div>\n' + moving.html(script=False)
            + "\n</body></html>\n")
    (tmp_path / "fold.html").write_text(page, encoding="utf-8")
    browser.events.clear()
    browser.local = None
    browser.open((tmp_path / "fold.html").resolve().as_uri(), settle_s=0.0)
    state = lambda k: viewer_state(browser, k)
    deadline = time.monotonic() + 60
    while not (state(0) and state(1) and state(0)["frames"] > 1) and time.monotonic() < deadline:
        time.sleep(0.1)       # both started, and the view in sight has drawn
    before = state(1)
    time.sleep(1.5)
    below = state(1)
    assert below is not None and below["frames"] == before["frames"] <= 1, \
        f"the view below the fold draws: {before} then {below}"
    assert not below["playing"] and below["time"] == 0.0, f"the animation below the fold plays: {below}"

    browser.evaluate("document.querySelectorAll('.kr5-view')[1].scrollIntoView({block: 'center'})")
    deadline = time.monotonic() + 30
    while state(1)["frames"] < below["frames"] + 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    first = _pane_shot(browser, 1)
    time.sleep(1.0)
    later = _pane_shot(browser, 1)
    seen = state(1)
    changed = int((np.abs(first - later).max(axis=-1) > 40).sum())
    assert seen["playing"] and 0.0 < seen["time"] < 20.0, f"the animation in sight does not play: {seen}"
    assert changed > 500, f"the animation in sight does not move on screen ({changed} px changed)"

    browser.evaluate("window.scrollTo(0, 0)")
    away, deadline = state(1), time.monotonic() + 15
    while time.monotonic() < deadline:       # the page takes its time to see the scroll when loaded
        time.sleep(0.3)
        now, away = away, state(1)
        if now == away:
            break
    time.sleep(1.0)
    still_away = state(1)
    assert still_away["frames"] == away["frames"] and still_away["time"] == away["time"], \
        f"the view out of sight draws on: {away} then {still_away}"
    browser.evaluate("document.querySelectorAll('.kr5-view')[1].scrollIntoView({block: 'center'})")
    deadline = time.monotonic() + 30
    while state(1)["frames"] <= still_away["frames"] + 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    back = state(1)
    assert back["frames"] > still_away["frames"] and back["time"] > still_away["time"], \
        f"the animation does not go on when back in sight: {still_away} then {back}"
    top = state(0)
    assert not top["playing"] and top["time"] == 0.0, f"the view with play=False plays: {top}"
    assert browser.problems() == [], browser.problems()
