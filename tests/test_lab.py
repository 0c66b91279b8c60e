"""The course as a student meets it: JupyterLab started exactly as `make lab` starts it (its two
steps: the working folder, then `jupyter lab` with make's flags), the chapters run in headless
Chromium, the widgets clicked and dragged through the page, the robot's pixels measured in the 3D view.

Each live check is also made in a fresh kernel with the page channel taken out of the widgets
(kr5lib.viz.live patched in the kernel to leave it out), and must then see no movement: the checks
can fail. One JupyterLab server and one Chromium serve the whole module; a chapter that a live check
needs is run and saved once, as part of the lab run the git status test looks at, and stays open. The
pendant's and viz.jog's own page checks run in notebooks of their own, written into the working folder.
"""
import base64
import io
import json
import shlex
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import browser  # tests/browser.py

ROOT = Path(__file__).resolve().parents[1]

APP = "window.jupyterapp"
NB = f"{APP}.shell.currentWidget"
KERNEL = browser.KERNEL

# Take the channel out of every widget the course builds (what PendantPanel.widget() did before).
DROP_CHANNEL = ("import ipywidgets, kr5lib.viz as _viz\n"
                "_viz.live = lambda *children, layout=None: ipywidgets.VBox(list(children))")


class Lab:
    """The module's lab: make lab's working folder, its server and one Chromium on it; what git saw
    of the project before the working folder was made; the notebooks the lab has opened and saved."""

    def __init__(self, work, server, page, before):
        self.work, self.server, self.page, self.before = work, server, page, before
        self.start = page.eval(f"{NB}.context.path")          # what the page opened first
        self.kernel = page.eval(f"{KERNEL}.id")                 # the start page's kernel
        self.seen = {}          # path -> (saved copy differs from the committed file, outputs saved or None)


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    if not browser.available():
        pytest.fail(f"{browser.CHROMIUM} is missing: install Debian's chromium (the browser checks need it)")
    work = tmp_path_factory.mktemp("lab") / "work"
    lines = subprocess.run(["make", "-s", "-n", "-C", str(ROOT), "lab", f"PORT={browser.free_port()}", f"WORK={work}"],
                           capture_output=True, text=True, check=True).stdout.splitlines()
    prepare = next(l for l in lines if "kr5lib.lab" in l)
    jupyter = next(l for l in lines if " lab " in l and "jupyter" in l)
    assert f"--ServerApp.root_dir={work}" in jupyter, jupyter
    before = _git_state()
    subprocess.run(shlex.split(prepare), cwd=ROOT, check=True, capture_output=True, text=True)
    argv = shlex.split(jupyter)
    argv[0] = str(ROOT / argv[0])
    with browser.jupyterlab_server(argv=argv) as server:
        with browser.chromium(server.url("/")) as page:
            page.ws.settimeout(300)              # a page busy drawing answers late on a loaded machine
            browser.wait_for_notebook(page)
            yield Lab(work, server, page, before)


def open_notebook(page, path, kernel=None):
    """Open path (or bring its tab to the front) and wait for its kernel to be idle; with kernel (an
    id), a new tab of path is given that running kernel instead of one of its own."""
    with_kernel = f", kernel: {{id: '{kernel}'}}" if kernel else ""
    page.eval(f"{APP}.commands.execute('docmanager:open', {{path: '{path}'{with_kernel}}}).then(() => true)")
    try:
        page.wait_for(f"{NB} && {NB}.context && {NB}.context.path === '{path}'", timeout=60)
    except TimeoutError:
        raise AssertionError(page.eval(f"""JSON.stringify({{current: {NB} && {NB}.context && {NB}.context.path,
            tabs: Array.from({APP}.shell.widgets('main')).map(w => w.context ? w.context.path : w.id),
            dialogs: Array.from(document.querySelectorAll('.jp-Dialog')).map(d => d.innerText)}})"""))
    page.wait_for(browser.KERNEL_READY, timeout=90)
    page.wait_for(f"{KERNEL}.status === 'idle'", timeout=90)


def save(page):
    page.eval(f"{APP}.commands.execute('docmanager:save').then(() => true)")
    page.wait_for(f"!{NB}.context.model.dirty", timeout=60)


def close_notebook(page, shutdown=True):
    """Close the current notebook's tab (saved first if it has changed since it was opened, so that
    no dialog asks), with shutdown also shutting its kernel down."""
    page.eval(f"""(async function(){{ var w = {NB}; if ({'true' if shutdown else 'false'}) {{ await w.sessionContext.shutdown(); }}
        if (w.context.model.dirty) {{ await w.context.save(); }} w.close(); return true; }})()""")


def errors_shown(page):
    errors = page.eval(f"""Array.from({NB}.node.querySelectorAll('.jp-OutputArea-output[data-mime-type="application/vnd.jupyter.stderr"] pre, .jp-RenderedText[data-mime-type="application/vnd.jupyter.error"]')).map(e => e.textContent.slice(0, 400))""")
    return [e for e in errors if "Error" in e]


def run_all(page, timeout=240):
    """Run every cell of the current notebook and wait until each code cell has its number."""
    page.eval(f"{APP}.commands.execute('notebook:run-all-cells').then(() => true)")
    page.wait_for(f"""(function(){{ var n = {NB}; var cells = n.content.widgets;
        for (var i = 0; i < cells.length; i++) {{ var m = cells[i].model;
            if (m.type === 'code' && m.sharedModel.source.trim() && !m.executionCount) {{ return false; }} }}
        return n.sessionContext.session.kernel.status === 'idle'; }})()""", timeout=timeout, every=0.5)
    assert not errors_shown(page), errors_shown(page)


def rewritten(lab, path):
    """Whether the lab's saved copy of path differs from the committed file."""
    import nbformat

    return nbformat.reads((lab.work / path).read_text(), 4) != nbformat.reads((ROOT / path).read_text(), 4)


def visit(lab, path, keep=False):
    """What a student's lab does to a notebook it runs, once per notebook and module: open it, save
    it (the copy must then hold what the committed file holds), run it whole and save it (the copy
    must then hold outputs). With keep its tab stays open with its kernel (a live check uses them);
    a notebook visited before is only brought to the front then."""
    page = lab.page
    if path in lab.seen:
        if keep:
            open_notebook(page, path)
        return
    open_notebook(page, path)
    save(page)
    changed = rewritten(lab, path)
    run_all(page, timeout=600)
    save(page)
    lab.seen[path] = (changed, any(c.get("outputs") for c in json.loads((lab.work / path).read_text())["cells"]))
    if not keep:
        close_notebook(page)


def open_and_save(lab, paths):
    """What a student's lab does to notebooks it opens and does not run: all opened at once in tabs
    behind the current one, each given the start page's kernel (what the lab writes on open comes
    from the python3 kernel it connects to, which that kernel is: no kernel started and shut down for
    them), saved with Save All once each is connected to its kernel, and closed. The copies must
    then hold what the committed files hold. (A tab behind the current one is not drawn: the same
    model, kernel connection and save as in front, at a third of the browser's work.)"""
    page = lab.page
    tabs = (f"Array.from({APP}.shell.widgets('main')).filter(function(w) {{"
            f" return w.context && {json.dumps(paths)}.indexOf(w.context.path) >= 0; }})")
    for path in paths:
        page.eval(f"{APP}.commands.execute('docmanager:open', {{path: '{path}', kernel: {{id: '{lab.kernel}'}},"
                  " options: {activate: false}}).then(() => true)")
    page.wait_for(f"""{tabs}.length === {len(paths)} && {tabs}.every(function(w) {{ var s = w.sessionContext.session;
        return w.context.isReady && s && s.kernel && s.kernel.connectionStatus === 'connected' && s.kernel.status === 'idle'; }})""",
                  timeout=120)
    page.eval(f"{APP}.commands.execute('docmanager:save-all').then(() => true)")
    page.wait_for(f"{tabs}.every(function(w) {{ return !w.context.model.dirty; }})", timeout=60)
    page.eval(f"{tabs}.forEach(function(w) {{ w.close(); }}); true")
    page.wait_for(f"{tabs}.length === 0", timeout=60)
    for path in paths:
        lab.seen[path] = (rewritten(lab, path), None)


def wide_3d_outputs(page):
    """How many outputs holding a 3D view are wider than their cell (would show a horizontal scrollbar)."""
    return page.eval(f"""Array.from({NB}.node.querySelectorAll('.jp-OutputArea-output'))
        .filter(e => e.querySelector('.kr5-view') && e.scrollWidth > e.clientWidth).length""")


def run_cell(page, index, timeout=120):
    """Run the current notebook's cell at index alone and wait for its number."""
    page.eval(f"""(async function(){{ var n = {NB}; n.content.deselectAll(); n.content.activeCellIndex = {index};
        await {APP}.commands.execute('notebook:run-cell'); return true; }})()""")
    page.wait_for(f"!!{NB}.content.widgets[{index}].model.executionCount && {KERNEL}.status === 'idle'", timeout=timeout)


def cell_index(page, tag):
    return page.eval(f"{NB}.content.widgets.findIndex(w => w.node.getAttribute('data-kr5-test') === '{tag}')")


def without_channel(page):
    """The current notebook's outputs cleared and its kernel restarted with the widgets carrying no channel."""
    page.eval(f"{APP}.commands.execute('notebook:clear-all-cell-outputs').then(() => true)")
    page.eval(f"{KERNEL}.restart().then(() => true)")
    page.wait_for(browser.KERNEL_READY + f" && {KERNEL}.status === 'idle'", timeout=90)
    page.eval(f"{KERNEL}.requestExecute({{code: {DROP_CHANNEL!r}}}).done.then(() => true)")


def control_run(page, index):
    """The negative control's notebook: outputs cleared, a fresh kernel in which the widgets carry no
    channel, and only the chapter's first code cell (its imports) and the widget's cell (at index) run."""
    without_channel(page)
    first = page.eval(f"{NB}.content.widgets.findIndex(w => w.model.type === 'code' && w.model.sharedModel.source.trim())")
    assert 0 <= first < index, (first, index)
    for i in (first, index):
        run_cell(page, i)
    assert not errors_shown(page), errors_shown(page)


CELL_WITH = """(function(){{ var cells = Array.from({nb}.node.querySelectorAll('.jp-Cell'));
    var c = cells.find(function(c) {{ return {test}; }}); if (!c) {{ return null; }}
    c.setAttribute('data-kr5-test', '{tag}'); return true; }})()"""


def tag_cell(page, tag, test):
    """Mark the first cell of the current notebook for which the JS test (on `c`) holds."""
    page.wait_for(CELL_WITH.format(nb=NB, test=test, tag=tag) + " !== null", timeout=60)
    page.wait_for(f"!!{NB}.node.querySelector('[data-kr5-test={tag}] .kr5-view [data-kr5=on]')", timeout=60)


# a few frames for meshcat to draw (a view that comes into sight starts drawing on the next ones)
FRAMES = "for (var i = 0; i < 4; i++) { await new Promise(function(r) { requestAnimationFrame(function() { r(); }); }); }"


def view_pixels(page, tag, settle=True):
    """The 3D view of the tagged cell as an RGB array, its readout hidden (the robot only); with
    settle, the first shot that equals the one before (the view has drawn and stopped)."""
    q = f"{NB}.node.querySelector('[data-kr5-test={tag}] .kr5-view')"

    def shot():
        rect = page.eval(f"""(async function(){{ var v = {q}; v.scrollIntoView({{block: 'center'}});
            var r = v.querySelector('.kr5-readout'); if (r) {{ r.style.visibility = 'hidden'; }}
            {FRAMES} var b = v.getBoundingClientRect(); return [b.x, b.y, b.width, b.height]; }})()""")
        png = page.call("Page.captureScreenshot", format="png", clip={
            "x": rect[0] + 2, "y": rect[1] + 24, "width": rect[2] - 4, "height": rect[3] - 28, "scale": 1})
        page.eval(f"(function(){{ var r = {q}.querySelector('.kr5-readout'); if (r) {{ r.style.visibility = ''; }} }})()")
        return np.asarray(Image.open(io.BytesIO(base64.b64decode(png["data"]))).convert("RGB"), dtype=int)

    last = shot()
    if not settle:
        return last
    for _ in range(40):
        now = shot()
        if now.shape == last.shape and moved(now, last) == 0:
            return now
        last = now
    raise AssertionError("the view never stopped changing")


def moved(a, b):
    """How many pixels changed between two shots of a view."""
    return int((np.abs(a - b).max(axis=2) > 40).sum())


def readout(page, tag):
    return page.eval(f"(function(){{ var r = {NB}.node.querySelector('[data-kr5-test={tag}] .kr5-readout'); return r ? r.textContent : null; }})()")


def click_button(page, tag, text, nth=0, scroll=True):
    """Click a widget button of the tagged cell through the DOM (what a mouse click fires); with
    scroll, the button is brought into sight first (else the page stays where it is)."""
    assert page.eval(f"""(function(){{ var b = Array.from({NB}.node.querySelectorAll('[data-kr5-test={tag}] button'))
        .filter(function(b) {{ return b.textContent.trim() === {text!r}; }})[{nth}];
        if (!b) {{ return false; }} if ({'true' if scroll else 'false'}) {{ b.scrollIntoView({{block: 'center'}}); }}
        b.click(); return true; }})()"""), text


def pendant_checks(page, watch_s=15.0):
    """Jog A1 + three times, record, replay, all by clicking: (pixels moved by the jog, readout before
    and after, largest change between shots during the replay, seconds from the kernel's answer to
    the replay's click to that change)."""
    tag_cell(page, "pendant", "c.querySelector('.kr5-view') && c.querySelector('.jupyter-widgets button')")
    before, text0 = view_pixels(page, "pendant"), readout(page, "pendant")
    for _ in range(3):
        click_button(page, "pendant", "+", 0)         # A1 + 10 deg each
        browser.kernel_done(page)
    after, text1 = view_pixels(page, "pendant"), readout(page, "pendant")
    click_button(page, "pendant", "record point")
    browser.kernel_done(page)
    # the view in sight, where its replay will play, as it is before the click (the jogged pose: the
    # replay ends at HOME)
    first = prev = view_pixels(page, "pendant", settle=False)
    click_button(page, "pendant", "replay", scroll=False)
    # shots from the click on, until one differs from the one before it or from the view before the
    # click, or watch_s have passed since the kernel answered the click: the animation starts when the
    # page has the new keyframes, which on a busy machine takes a while, and on an idle one it can be
    # over before the kernel is idle again, or before a first shot after the click
    page.eval(f"window.kr5answered = false; {browser.EMPTY_REQUEST}.done.then(function() {{ window.kr5answered = true; }}); true")
    most, start, answered = 0, time.monotonic(), None
    while most <= 400:
        if answered is None and page.eval("window.kr5answered"):
            answered = time.monotonic()
        if answered is not None and time.monotonic() - answered > watch_s:
            break
        assert time.monotonic() - start < 300, "the kernel did not answer the replay's click in 300 s"
        shot = view_pixels(page, "pendant", settle=False)
        most, prev = max(most, moved(prev, shot), moved(first, shot)), shot
    took = max(0.0, time.monotonic() - (answered or start))        # from the kernel's answer to the change
    browser.kernel_done(page)
    return moved(before, after), (text0, text1), most, took


def jog_slider_check(page):
    """Drag the A1 slider of chapter 01's jog view with the mouse: pixels moved in its view."""
    tag_cell(page, "jog", "c.querySelector('.kr5-view') && c.querySelector('.widget-slider')")
    before = view_pixels(page, "jog")
    handle = page.eval(f"""(function(){{ var h = {NB}.node.querySelector('[data-kr5-test=jog] .widget-slider .noUi-handle');
        h.scrollIntoView({{block: 'center'}}); var b = h.getBoundingClientRect();
        return [b.x + b.width / 2, b.y + b.height / 2]; }})()""")
    x, y = handle
    page.call("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=y)
    page.call("Input.dispatchMouseEvent", type="mousePressed", x=x, y=y, button="left", clickCount=1)
    for dx in range(10, 130, 10):
        page.call("Input.dispatchMouseEvent", type="mouseMoved", x=x + dx, y=y, button="left", buttons=1)
        time.sleep(0.03)
    page.call("Input.dispatchMouseEvent", type="mouseReleased", x=x + 120, y=y, button="left", clickCount=1)
    browser.kernel_done(page)
    value = page.eval(f"{NB}.node.querySelector('[data-kr5-test=jog] .widget-slider .widget-readout').textContent")
    return moved(before, view_pixels(page, "jog")), float(value)


CAPSTONE, JOG_CHAPTER, START = ("notebooks/11_capstone.ipynb", "notebooks/01_dh_parameters.ipynb",
                                "notebooks/00_introduction.ipynb")


# Every chapter and exercise is opened and saved (what a student's lab does to a file it opens; those not
# run all at once, in tabs behind the current one); three
# exercises (01, the first; 07, the one with a 3D view; 11, the capstone's program) and the chapters the
# live checks below click in (00, a 3D view; 01, sympy, figures, views and the jog sliders; 11, the
# pendant and the welding cell) are also run whole and saved, in the same lab, once: a live check finds
# its chapter run (and runs it there itself when this test did not run first). Every exercise and
# chapter runs under nbval (test_exercises.py, test_notebooks.py) and every chapter's page in
# test_every_view.py; the other exercises' checks show in the lab as these three's do, and what the lab
# saves of any of them goes to the same working folder, which is what this test holds. It is the module's
# first test: the chapters it runs stay open for the live checks below.
LAB_OPEN = [f"{folder}/{p.name}" for folder in ("exercises", "notebooks") for p in sorted((ROOT / folder).glob("*.ipynb"))]
LIVE = (START, JOG_CHAPTER, CAPSTONE)
LAB_RUN = [f"exercises/{n}.ipynb" for n in ("01_dh_parameters", "07_kinematic_simulation", "11_capstone")] + list(LIVE)


@pytest.mark.browser
def test_a_lab_run_that_opens_every_chapter_and_exercise_and_runs_six_leaves_git_status_clean(lab):
    """make lab's own two steps (the working folder, then JupyterLab on it) in a real lab: every
    chapter and exercise opened and saved (the copy holds what the committed file holds: it
    already carries the metadata the lab writes on open), three exercises and the chapters of the live
    checks run and saved; the project's files, as git sees them, are what they were, and the work
    is in the working folder."""
    open_and_save(lab, [p for p in LAB_OPEN if p not in LAB_RUN and p not in lab.seen])
    for path in LAB_RUN:
        visit(lab, path, keep=path in LIVE)
    changed = [p for p in LAB_OPEN if lab.seen[p][0]]
    assert changed == [], f"opened and saved in the lab, these differ from the committed files: {changed}"
    assert _git_state() == lab.before, "the lab run changed files of the project"
    for path in LAB_RUN:
        assert lab.seen[path][1], f"{path}: the lab saved no outputs into the working copy"


@pytest.mark.browser
def test_make_lab_serves_the_project_and_starts_on_chapter_00(lab):
    server, page = lab.server, lab.page
    assert lab.start == "notebooks/00_introduction.ipynb"      # the start page
    for path in ("notebooks/00_introduction.ipynb", "exercises/01_dh_parameters.ipynb"):
        model = server.api(f"contents/{path}")
        assert model["type"] == "notebook" and model["content"]["cells"], path
    import urllib.request

    html = urllib.request.urlopen(server.url("/lab/tree/exercises/01_dh_parameters.ipynb")).read().decode()
    assert "jupyter-config-data" in html
    # the README's path, click by click: up to the project folder, exercises, the first exercise
    click_at(page, ".jp-FileBrowser .jp-BreadCrumbs-home")
    double_click_at(page, ".jp-FileBrowser .jp-DirListing-item[title^='Name: exercises']")
    double_click_at(page, ".jp-FileBrowser .jp-DirListing-item[title^='Name: 01_dh_parameters.ipynb']")
    page.wait_for(f"{NB}.context.path === 'exercises/01_dh_parameters.ipynb'", timeout=60)
    close_notebook(page)


def _center(page, selector, timeout=30):
    page.wait_for(f"!!document.querySelector({selector!r})", timeout=timeout)
    return page.eval(f"""(function(){{ var e = document.querySelector({selector!r}); e.scrollIntoView({{block: 'center'}});
        var b = e.getBoundingClientRect(); return [b.x + b.width / 2, b.y + b.height / 2]; }})()""")


def click_at(page, selector, count=1):
    """A real mouse click (count=2: a double click) on the element, as the page receives it (the
    next click waits for its own element, which only the folder this one opens shows)."""
    x, y = _center(page, selector)
    page.call("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=y)
    for n in range(1, count + 1):
        page.call("Input.dispatchMouseEvent", type="mousePressed", x=x, y=y, button="left", clickCount=n)
        page.call("Input.dispatchMouseEvent", type="mouseReleased", x=x, y=y, button="left", clickCount=n)


def double_click_at(page, selector):
    click_at(page, selector, count=2)


@pytest.mark.browser
def test_the_capstone_pendant_moves_its_robot_when_clicked_in_the_page(lab):
    page = lab.page
    visit(lab, CAPSTONE, keep=True)
    assert wide_3d_outputs(page) == 0
    jog_px, (text0, text1), replay_px, took = pendant_checks(page)
    assert jog_px > 400, f"A1 + 30 deg moved only {jog_px} pixels of the pendant's view"
    assert text0 != text1 and text1.startswith("X") and "S 'B" in text1 and "T 'B" in text1, (text0, text1)
    assert replay_px > 400, f"the replay did not animate the view ({replay_px} pixels changed)"

    # the same clicks with the channel left out of the widget: the checks see nothing move (the
    # replay watched, once the kernel has answered, three times as long as it took above to show, at least 3 s)
    control_run(page, cell_index(page, "pendant"))
    jog_px, (text0, text1), replay_px, _ = pendant_checks(page, watch_s=min(15.0, max(3.0, 3 * took)))
    assert jog_px < 30 and text0 == text1 and replay_px < 30, (jog_px, text0, text1, replay_px)


@pytest.mark.browser
def test_a_jog_slider_of_chapter_01_moves_its_robot_when_dragged(lab):
    page = lab.page
    visit(lab, JOG_CHAPTER, keep=True)
    assert wide_3d_outputs(page) == 0
    px, a1 = jog_slider_check(page)
    assert a1 > 5.0, f"the drag did not move the slider (A1 = {a1})"
    assert px > 400, f"A1 = {a1} deg moved only {px} pixels of the view"

    control_run(page, cell_index(page, "jog"))
    px, a1 = jog_slider_check(page)
    assert a1 > 5.0 and px < 30, (a1, px)


# --- page checks on notebooks of their own, written into the lab's working folder ----------------

def open_scratch(lab, name, notebook):
    """Write notebook (a dict) as scratch/NAME into the lab's working folder and open it in the lab,
    with a kernel of its own; returns its path."""
    path = f"scratch/{name}"
    (lab.work / "scratch").mkdir(exist_ok=True)
    (lab.work / path).write_text(json.dumps(notebook))
    open_notebook(lab.page, path)
    return path


@pytest.mark.browser
def test_the_sliders_of_viz_jog_move_the_robot_live_in_the_lab(lab):
    """The whole live path: JupyterLab, the jog sliders' kernel callback, the page channel, the view;
    without the channel the view stays where it is while the slider's value reaches the page."""
    page = lab.page
    open_scratch(lab, "live.ipynb", browser.JOG_NOTEBOOK)
    try:
        browser.run_jog_notebook(page)
        assert page.eval(browser.A1_PROBE) == pytest.approx(1.0)          # A1 = 0 at the start
        waited = [browser.move_a1_and_wait(page, a1) for a1 in (60.0, -120.0)]
        assert all(0 <= ms < 5000 for ms in waited), f"the view did not follow the slider: {waited} ms"

        # the control: the same move in a fresh kernel whose sliders carry no channel, watched three
        # times as long as the slowest move above took (at least 2 s)
        without_channel(page)
        browser.run_jog_notebook(page)
        watch_ms = max(2000, 3 * max(waited))
        assert browser.move_a1_and_wait(page, 60.0, timeout_ms=watch_ms) == -1, "the view moved without the channel"
        browser.kernel_done(page)
        assert page.eval(f"parseFloat({NB}.content.node.querySelector('.widget-slider .widget-readout').textContent)") == 60.0
    finally:
        close_notebook(page)


PENDANT_NOTEBOOK = {
    "cells": [{"cell_type": "code", "metadata": {}, "execution_count": None, "outputs": [],
               "source": "from kr5lib.pendant import Pendant, PendantPanel\n"
                         "panel = PendantPanel(Pendant())\npanel.show()"}],
    "metadata": {"kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"}},
    "nbformat": 4, "nbformat_minor": 5,
}

# what a student's hand does, through the current notebook's own elements: a click on a button, a
# value typed into a number field (then Enter), a choice in a drop-down; and what it shows in its status
PAGE_JS = r"""
window.kr5pen = {
  all: function(selector) { return Array.from(window.jupyterapp.shell.currentWidget.content.node.querySelectorAll(selector)); },
  button: function(text) { return kr5pen.all('button').filter(function(b) { return b.textContent.trim() === text; })[0]; },
  click: function(text) { var b = kr5pen.button(text); b.scrollIntoView({block: 'center'}); b.click(); return true; },
  field: function(label) { return kr5pen.all('.widget-inline-hbox')
      .filter(function(w) { var l = w.querySelector('label'); return l && l.textContent.trim() === label; })[0]; },
  type: function(label, value) { var input = kr5pen.field(label).querySelector('input');
      input.focus(); input.value = String(value);
      input.dispatchEvent(new Event('input', {bubbles: true}));
      input.dispatchEvent(new KeyboardEvent('keydown', {key: 'Enter', keyCode: 13, bubbles: true}));
      input.dispatchEvent(new Event('change', {bubbles: true})); input.blur(); return true; },
  choose: function(label, value) { var s = kr5pen.field(label).querySelector('select');
      s.value = value; s.dispatchEvent(new Event('change', {bubbles: true})); return true; },
  status: function() { var h = kr5pen.all('.widget-html')
      .filter(function(w) { return w.textContent.indexOf('S ') >= 0 && w.querySelector('ol'); })[0];
      if (!h) { return null; } var span = h.querySelector('span');
      return {text: h.textContent, points: Array.from(h.querySelectorAll('li')).map(function(l) { return l.textContent; }),
              color: span ? getComputedStyle(span).color : null}; }
};
true"""


@pytest.mark.browser
def test_the_pendant_records_removes_and_refuses_through_the_page(lab, tmp_path):
    """Clicked and typed into in the lab: a PTP and a LIN recorded with their own speeds, the
    last one removed, a bad PTP speed refused at once, naming the point, in red."""
    page = lab.page
    open_scratch(lab, "pendant.ipynb", PENDANT_NOTEBOOK)
    try:
        page.eval(f"{APP}.commands.execute('notebook:run-all-cells')")
        page.eval(PAGE_JS)
        page.wait_for("kr5pen.all('button').length >= 12", timeout=180)
        page.wait_for("kr5pen.status() !== null", timeout=60)

        def status_shows(text, timeout=60):
            page.wait_for(f"(kr5pen.status() || {{text: ''}}).text.indexOf({json.dumps(text)}) >= 0", timeout=timeout)
            return page.eval("kr5pen.status()")

        assert status_shows("wrist singularity")["points"] == []          # empty, and it says why at HOME
        page.eval("kr5pen.click('A5 to 30 deg')")
        page.wait_for("(kr5pen.status() || {text: 'wrist singularity'}).text.indexOf('wrist singularity') < 0")
        page.eval("kr5pen.click('+')")                                   # A1 + 10
        page.eval("kr5pen.type('PTP %', 40)")
        browser.kernel_done(page)                          # the typed value has reached the panel
        page.eval("kr5pen.click('record point')")
        st = status_shows("recorded P1: PTP at 40 %")
        assert st["color"] == "rgb(26, 127, 55)" and len(st["points"]) == 1   # green: done
        page.eval("kr5pen.click('+')")
        page.eval("kr5pen.choose('record as', 'LIN')")
        page.eval("kr5pen.type('LIN m/s', 0.3)")
        browser.kernel_done(page)                          # the typed value has reached the panel
        page.eval("kr5pen.click('record point')")
        st = status_shows("recorded P2: LIN at 0.3 m/s")
        assert [p.split(" [")[0] + " at " + p.split(" at ")[-1] for p in st["points"]] == ["PTP at 40 %", "LIN at 0.3 m/s"]
        page.eval("kr5pen.click('remove last point')")
        assert len(status_shows("removed P2")["points"]) == 1
        page.eval("kr5pen.choose('record as', 'PTP')")
        page.eval("kr5pen.type('PTP %', 0.1)")
        browser.kernel_done(page)                          # the typed value has reached the panel
        page.eval("kr5pen.click('record point')")
        st = status_shows("not recorded: P2 (PTP): speed 0.1 % is outside 1..100 %")
        assert st["color"] == "rgb(187, 0, 0)" and len(st["points"]) == 1   # red: refused, nothing added
    except Exception:
        shot = page.call("Page.captureScreenshot", format="png", captureBeyondViewport=True)["data"]
        (tmp_path / "pendant.png").write_bytes(base64.b64decode(shot))          # to look at
        raise
    finally:
        close_notebook(page)


@pytest.mark.browser
def test_the_lab_terminal_carries_no_warning_flood_and_3d_outputs_no_scrollbar(lab):
    server, page = lab.server, lab.page
    visit(lab, START, keep=True)
    # no 3D output is wider than its cell (no horizontal scrollbar)
    assert page.eval(f"{NB}.node.querySelectorAll('.kr5-view').length") >= 1 and wide_3d_outputs(page) == 0
    log = server.log()
    assert "Kernel started" in log
    assert "without encryption" not in log, log[-3000:]
    # Left: JupyterLab's note that a notebook it opens carries no signature yet, and tornado's note,
    # once per server, that jupyter_server's websocket ping timeout (90 s) exceeds its interval (30 s);
    # making them equal would have jupyter_server close every websocket after 30 s.
    # Also jupyter_server's note on a kernel socket closed while a message was on its way, which the
    # restart of the negative-control test's kernel can cause once.
    known = ("is not trusted", "websocket_ping_timeout", "Setting websocket_ping_timeout",
             "Got events for closed stream")
    warnings = [l for l in log.splitlines() if l.startswith("[W") and not any(k in l for k in known)]
    assert warnings == [], "\n".join(warnings)
    assert sum("websocket_ping_timeout" in l for l in log.splitlines() if l.startswith("[W")) <= 1
    assert "Traceback" not in log, log[-3000:]
    # and nothing in the page asks about the network (the news question of a default JupyterLab)
    assert not page.eval("document.body.innerText.indexOf('Jupyter news') >= 0")


# --- the student's own copies: nothing the lab saves reaches a file of the course ------------------

COURSE_NOTEBOOKS = sorted(p for folder in ("notebooks", "solutions", "exercises") for p in (ROOT / folder).glob("*.ipynb"))


def jupyter_metadata():
    """What JupyterLab writes into a notebook's metadata when its python3 kernel starts: the kernel
    spec's names and the kernel's language_info (ipykernel's, with this Python's version)."""
    from ipykernel.ipkernel import IPythonKernel
    from jupyter_client.kernelspec import KernelSpecManager

    spec = KernelSpecManager().get_kernel_spec("python3")
    return {"kernelspec": {"display_name": spec.display_name, "language": spec.language, "name": "python3"},
            "language_info": dict(IPythonKernel.language_info)}


@pytest.mark.parametrize("path", COURSE_NOTEBOOKS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_a_committed_notebook_already_carries_the_metadata_jupyter_writes_on_open(path):
    import json

    meta = json.loads(path.read_text(encoding="utf-8"))["metadata"]
    want = jupyter_metadata()
    assert {k: meta.get(k) for k in want} == want, (
        f"{path.relative_to(ROOT)}: opening it in the lab would rewrite its metadata to {want}")


def test_the_working_folder_is_made_once_and_a_students_edits_are_kept(tmp_path):
    import json

    from kr5lib import lab as worklab

    course = tmp_path / "course"
    for folder in worklab.FOLDERS:
        (course / folder).mkdir(parents=True)

    def notebook(*sources):
        return json.dumps({"cells": [{"cell_type": "code", "id": f"c{i}", "metadata": {}, "execution_count": None,
                                      "outputs": [], "source": s} for i, s in enumerate(sources)],
                           "metadata": {}, "nbformat": 4, "nbformat_minor": 5})

    (course / "notebooks" / "00_intro.ipynb").write_text(notebook("x = 1"))
    (course / "exercises" / "01_dh.ipynb").write_text(notebook("def f(): raise NotImplementedError"))
    work = course / "work"
    said = worklab.prepare(course, work)
    assert said == ["copied notebooks/00_intro.ipynb into work/notebooks/",
                    "copied exercises/01_dh.ipynb into work/exercises/"]
    mine = work / "exercises" / "01_dh.ipynb"
    # the student answers the exercise; chapter 00 is only run (outputs and metadata change)
    mine.write_text(notebook("def f(): return 1"))
    ran = json.loads((work / "notebooks" / "00_intro.ipynb").read_text())
    ran["cells"][0]["outputs"] = [{"output_type": "stream", "name": "stdout", "text": "1\n"}]
    ran["metadata"] = jupyter_metadata()
    (work / "notebooks" / "00_intro.ipynb").write_text(json.dumps(ran))
    assert worklab.prepare(course, work) == []                     # a later start changes nothing
    assert "return 1" in mine.read_text()
    # a new version of the course: both files change, and a chapter is added
    (course / "notebooks" / "00_intro.ipynb").write_text(notebook("x = 2"))
    (course / "exercises" / "01_dh.ipynb").write_text(notebook("def f(): raise NotImplementedError", "# new"))
    (course / "notebooks" / "02_fk.ipynb").write_text(notebook("y = 3"))
    said = worklab.prepare(course, work)
    assert "updated work/notebooks/00_intro.ipynb to the course's new version (you had not edited it)" in said
    assert "copied notebooks/02_fk.ipynb into work/notebooks/" in said
    kept = [s for s in said if s.startswith("kept your work/exercises/01_dh.ipynb")]
    assert kept and "rename your copy" in kept[0], said
    assert "return 1" in mine.read_text() and "x = 2" in (work / "notebooks" / "00_intro.ipynb").read_text()
    # the documented way in: rename the copy, start again; the work is in the renamed file
    mine.rename(mine.with_name("01_dh-mine.ipynb"))
    assert worklab.prepare(course, work) == ["copied exercises/01_dh.ipynb into work/exercises/"]
    assert "# new" in mine.read_text() and "return 1" in (work / "exercises" / "01_dh-mine.ipynb").read_text()
    assert worklab.prepare(course, work) == []
    assert not list(work.rglob("*.part"))


def test_the_working_folder_is_ignored_by_git():
    out = subprocess.run(["git", "check-ignore", "-q", "work/notebooks/00_introduction.ipynb"], cwd=ROOT)
    assert out.returncode == 0, "make lab's working folder work/ must be ignored by git"


def _git_state():
    """What git sees of the project's files: the status and the contents of every changed or new file."""
    status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=all"], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout
    files = {}
    for line in status.splitlines():
        p = ROOT / line[3:].strip('"')
        files[line[3:]] = p.read_bytes() if p.is_file() else None
    return status, files
