"""Every 3D output of every chapter draws and every formula is typeset: each chapter as nbval executed
it (tests/conftest.py: once per test run, in the tests' short mode KR5_FAST) is exported to HTML as
the static site exports it, served over http on 127.0.0.1 with the site's MathJax, and opened in one
headless Chromium; every view on the page (each display of a kr5lib.viz.View, a view shown twice
included) must have started its viewer, hold a WebGL canvas laid out at its pane's size and not
covered, and draw something besides the background, and no raw TeX may be left in the text
(tests/test_site.py's check). What a view draws is read from its canvas in the task that draws it
(tests/test_site.py's canvas_image); tests/test_site.py's site pages are checked on screenshots.

The background of a view is grey (its sky gradient and the floor grid, at most 20 apart between the
channels of a pixel); what the scene draws (the robot, frames, traces, the cell, points) is coloured.
A pane counts as drawn when at least 300 of its pixels are strongly coloured.
"""
import re
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from conftest import CHAPTERS, executed_notebook
from test_site import Page, canvas_image, keep_frames, serve, untypeset, wait_drawn

ROOT = Path(__file__).resolve().parents[1]
MIN_DRAWN_PX = 300

pytestmark = [pytest.mark.browser, pytest.mark.notebooks]


@pytest.fixture(scope="module")
def page():
    page = Page(width=1100, height=900)
    page.devtools.ws.settimeout(300)      # a page of a dozen viewers keeps its main thread busy a while
    yield page
    page.close()


@pytest.fixture(scope="module")
def site_folder(page):
    """A folder laid out as the site's (its offline stub, its MathJax) served over http: (folder, base URL)."""
    from kr5lib import site

    tmp = Path(tempfile.mkdtemp(prefix="kr5-every-view-"))
    (tmp / site._STUB).parent.mkdir(parents=True)
    (tmp / site._STUB).write_text("/* what the site puts here: no script from the network */\n")
    site._copy_mathjax(tmp)
    with serve(tmp) as base:
        page.local = base
        yield tmp, base
    shutil.rmtree(tmp, ignore_errors=True)


def open_page(page, url, timeout_s=300):
    """Load url and wait until every view on it has started (or the time is up): a chapter's page
    of several MB with a dozen WebGL viewers takes a while on a loaded machine."""
    page.call("Page.navigate", url=url)
    deadline = time.monotonic() + timeout_s
    while page.evaluate("document.readyState") != "complete":
        if time.monotonic() > deadline:
            raise RuntimeError(f"{url} did not load within {timeout_s} s")
        time.sleep(0.1)
    started = ("Array.from(document.querySelectorAll('.kr5-view')).every(function(v) {"
               " return v.firstElementChild && v.firstElementChild.getAttribute('data-kr5') === 'on'; })")
    while not page.evaluate(started) and time.monotonic() < deadline:
        time.sleep(0.1)


def drawn_pixels(img):
    a = np.asarray(img).astype(int)
    return int(((a.max(axis=-1) - a.min(axis=-1)) > 60).sum())


def panes(page):
    """Every view's pane on the page: started or not, with a canvas or not, where it is."""
    return page.evaluate("""Array.from(document.querySelectorAll('.kr5-view')).map(function(v, k){
        var pane = v.firstElementChild; v.scrollIntoView(); var r = v.getBoundingClientRect();
        return {k: k, id: pane ? pane.id : null, on: !!pane && pane.getAttribute('data-kr5') === 'on',
                canvases: v.querySelectorAll('canvas').length, x: r.left + window.scrollX,
                y: r.top + window.scrollY, w: r.width, h: r.height}; })""")


def cell_of(html_text, k):
    """The input prompt ([n]) of the cell above the k-th view in the exported page, for messages."""
    at = [m.start() for m in re.finditer(r'class="kr5-view"', html_text)][k]
    prompts = re.findall(r"In(?:&nbsp;|\s)\[(\d+)\]", html_text[:at])
    return f"[{prompts[-1]}]" if prompts else "[?]"


@pytest.mark.parametrize("chapter", CHAPTERS)
def test_every_3d_output_of_the_chapter_draws_and_every_formula_is_typeset(chapter, page, site_folder,
                                                                          chapter_run, tmp_path):
    from kr5lib import site

    nb = executed_notebook(chapter_run(chapter))
    text = site.export_html(nb, site.title_of(nb) or chapter, "")
    folder, base = site_folder
    (folder / f"{chapter}.html").write_text(text, encoding="utf-8")
    page.events.clear()
    try:
        open_page(page, f"{base}/{chapter}.html")
        keep_frames(page)
        formulas = untypeset(page)
        found = panes(page)
        blank = []
        for v in found:
            where = f"{chapter} {cell_of(text, v['k'])} view {v['k']} (#{v['id']})"
            if not (v["on"] and v["canvases"]):
                blank.append(f"{where}: {v['canvases']} canvases, viewer started: {v['on']}")
                continue
            # in sight, drawn (every animation on the page paused: that an animation plays in sight is
            # tests/test_site.py's check), and its canvas read as its viewer draws it
            page.evaluate(f"document.querySelectorAll('.kr5-view')[{v['k']}].scrollIntoView({{block: 'center'}})")
            wait_drawn(page, v["k"])     # (a view that never draws is found blank below)
            img, wrong = canvas_image(page, v["k"])
            if img is None or wrong:
                blank.append(f"{where}: {'; '.join(wrong)}")
                continue
            img.save(tmp_path / f"view{v['k']}.png")
            if drawn_pixels(img) < MIN_DRAWN_PX:
                blank.append(f"{where}: draws only background ({drawn_pixels(img)} coloured px)")
    finally:
        page.call("Page.navigate", url="about:blank")     # its viewers draw every frame: stop them
    ids = [v["id"] for v in found]
    twice = sorted({i for i in ids if ids.count(i) > 1})
    assert not blank and not twice, (f"blank 3D outputs: {blank}; element ids in the page twice: {twice}; "
                                     f"what the canvases drew in {tmp_path}")
    assert formulas["n"] > 0 and formulas["raw"] == [] and formulas["errors"] == 0, f"{chapter}: {formulas}"
    assert page.problems() == [], f"{chapter}: {page.problems()}"
