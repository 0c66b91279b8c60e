"""kr5lib.viz: the recorded scene, static HTML, live pushes, animation, kinematic simulation,
the robot on screen in headless Chromium, a notebook export that keeps its view, and no
viewer process left after nbval kills its kernel."""
import base64
import json
import os
import re
import subprocess
import sys
import time
import uuid
from pathlib import Path

import nbformat
import numpy as np
import psutil
import pytest
import umsgpack
from PIL import Image

from kr5lib import dh, kuka, layout, model, trajectory, viz
import browser  # tests/browser.py (pytest puts tests/ on sys.path)

ROOT = Path(__file__).resolve().parents[1]
HOME = [0.0, -90.0, 90.0, 0.0, 0.0, 0.0]


def commands(view):
    """The view's recorded meshcat commands, decoded."""
    return [umsgpack.unpackb(p) for p in view._cmds.values()]


def transform_of(view, path):
    for c in commands(view):
        if c["type"] == "set_transform" and c["path"] == "/meshcat" + path:
            return np.array(c["matrix"]).reshape(4, 4).T
    raise KeyError(path)


def property_of(view, path, key):
    for c in commands(view):
        if c["type"] == "set_property" and c["path"] == "/meshcat" + path and c["property"] == key:
            return c["value"]
    raise KeyError((path, key))


# --- the recorded scene ------------------------------------------------------------------------

def test_robot_links_sit_at_the_link_frames_of_the_chain():
    axes = [20.0, -70.0, 110.0, 30.0, -40.0, 60.0]
    view = viz.View().robot(axes)
    T = model.link_frames(axes)
    for k, link in enumerate(model.LINK_NAMES):
        assert np.allclose(transform_of(view, f"/kr5/{link}"), T[k], atol=1e-12), link


def test_set_axes_moves_the_links_and_keeps_one_command_per_path():
    view = viz.View().robot(HOME)
    n = len(view._cmds)
    view.set_axes([90, -90, 90, 0, 0, 0])
    assert len(view._cmds) == n
    flange_link = transform_of(view, "/kr5/mounting_flange")
    assert np.allclose(flange_link[:3, 3], [0, -0.8, 1.12], atol=1e-9)   # A1 = 90 turns it to -y


def test_offset_and_several_robots():
    view = viz.View().robot(HOME, name="a").robot(HOME, name="b", offset_mm=(0, 1500, 0))
    pa, pb = transform_of(view, "/a/wrist")[:3, 3], transform_of(view, "/b/wrist")[:3, 3]
    assert np.allclose(pb - pa, [0, 1.5, 0])


def test_axes_out_of_range_light_the_ring_of_that_joint_only():
    view = viz.View().robot([170, -90, 90, 0, 0, 0])
    rings = [property_of(view, f"/kr5/{model.LINK_NAMES[i + 1]}/limit", "visible") for i in range(6)]
    assert rings == [True, False, False, False, False, False]
    view.set_axes([0, -90, 90, 0, -135, 0])
    rings = [property_of(view, f"/kr5/{model.LINK_NAMES[i + 1]}/limit", "visible") for i in range(6)]
    assert rings == [False, False, False, False, True, False]


def test_equal_scenes_give_equal_bytes():
    a = viz.View().robot(HOME).target([800, 0, 1005, 0, 90, 0])
    b = viz.View().robot(HOME).target([800, 0, 1005, 0, 90, 0])
    assert list(a._cmds.values()) == list(b._cmds.values())
    assert a.id != b.id


def test_target_pose_and_matrix_agree_with_kuka():
    pose = [700, 200, 900, 30, 40, 50]
    view = viz.View().target(pose, name="goal")
    T = kuka.pose_to_matrix(pose)
    T[:3, 3] /= 1000
    assert np.allclose(transform_of(view, "/goal"), T, atol=1e-12)


def test_frames_need_one_label_each():
    with pytest.raises(ValueError, match="2 frames but 1 labels"):
        viz.View().frames([np.eye(4), np.eye(4)], ["0"])


def test_bad_input_is_named():
    view = viz.View().robot()
    with pytest.raises(ValueError, match="6 axes A1..A6 in deg, got shape \\(5,\\)"):
        view.set_axes([0, 0, 0, 0, 0])
    with pytest.raises(KeyError, match="no robot named 'other'"):
        view.set_axes(HOME, name="other")
    with pytest.raises(ValueError, match="at least 2 finite points"):
        view.trace([[0, 0, 0]])
    with pytest.raises(ValueError, match="sample 2 is not finite"):
        view.animate([0, 1, 2], [HOME, HOME, [np.nan] * 6])
    with pytest.raises(ValueError, match="must not decrease"):
        view.animate([0, 2, 1], [HOME, HOME, HOME])
    with pytest.raises(KeyError, match="no robot named 'arm' in this view \\(robots: kr5\\)"):
        view.readout("arm")
    with pytest.raises(KeyError, match="no robot named 'arm'"):
        view.follow_frames("arm")
    with pytest.raises(KeyError, match="robot 'kr5' has no frames; call follow_frames"):
        view.show_frames(True)
    assert viz.View().readout_text() == ""                     # no readout asked for: none drawn
    assert "kr5-readout" not in viz.View().robot().html()


# --- HTML and its size -------------------------------------------------------------------------

def test_viewer_script_goes_into_the_page_once_per_kernel():
    viz.reset_page()
    first = viz.View().robot()._repr_html_()
    second = viz.View().robot()._repr_html_()
    script = len(viz.viewer_script())
    assert len(first) - len(second) == pytest.approx(script, abs=200)
    viz.reset_page()
    assert len(viz.View().robot()._repr_html_()) == pytest.approx(len(first), abs=200)


def test_sizes_of_views():
    robot = viz.View().robot()
    assert robot.size_bytes() < 120_000                        # scene only: meshes, base64
    assert robot.size_bytes(standalone=True) < 1_000_000       # with meshcat's 0.85 MB script
    assert robot.html(standalone=True).count("MeshCat.Viewer(") >= 1


def test_standalone_page_carries_every_command_once():
    view = viz.View().robot().trace([[0, 0, 0], [100, 0, 0]])
    page = view.html(standalone=True)
    payload = json.loads(re.search(r"cmds = (\[.*?\]);", page).group(1))
    expected = [view._clones[k] if k in view._clones else v for k, v in view._cmds.items()]
    assert [c if isinstance(c, dict) else base64.b64decode(c) for c in payload] == expected
    assert sum(isinstance(c, dict) for c in payload) == len(model.LINK_NAMES)    # the robot's links


# --- live pushes and sliders ----------------------------------------------------------------------

def test_updates_reach_live_receivers_as_one_batch_per_move():
    view = viz.View().robot()
    batches = []
    view._sinks.append(batches.append)
    view.set_axes([10, -80, 100, 0, 20, 0])
    assert len(batches) == 1
    paths = [cmd["path"] for cmd, _ in batches[0] if cmd["type"] == "set_transform"]
    assert paths == [f"/meshcat/kr5/{link}" for link in model.LINK_NAMES]


def test_jog_sliders_move_the_robot():
    view, box = viz.jog(HOME)
    sliders = box.children[:6]
    assert [s.description for s in sliders] == ["A1", "A2", "A3", "A4", "A5", "A6"]
    assert [(s.min, s.max) for s in sliders] == [tuple(r) for r in kuka.LIMITS]
    sliders[0].value = 45.0
    expected = model.link_frames([45, -90, 90, 0, 0, 0])[7 - 1]
    assert np.allclose(transform_of(view, "/kr5/mounting_flange"), expected, atol=1e-12)


# --- animation and simulation ----------------------------------------------------------------------

def test_animation_keys_follow_the_samples():
    t = np.linspace(0, 2, 201)
    q = np.asarray(HOME) + np.outer(t / 2, [160, 0, 0, 0, 0, 0])     # A1 ends at 160 > 155
    view = viz.View().robot(HOME).animate(t, q, fps=25)
    anim = [c for c in commands(view) if c["type"] == "set_animation"][0]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    pos = clips["/meshcat/kr5/mounting_flange"]["tracks"][0]
    assert pos["name"] == ".position" and len(pos["keys"]) == 51       # thinned to 25 per second
    last = model.link_frames(q[-1])[6, :3, 3]
    assert np.allclose(pos["keys"][-1]["value"], last) and pos["keys"][-1]["time"] == 2.0
    ring = clips["/meshcat/kr5/column/limit"]["tracks"][0]
    visible = [k["value"] for k in ring["keys"]]
    assert visible[0] is False and visible[-1] is True
    assert "/meshcat/kr5/link_arm/limit" not in clips                # A2 never leaves its range


def test_quaternions_rebuild_the_rotations():
    R = model.link_frames(np.random.default_rng(1).uniform(-100, 100, (50, 6)))[:, 5, :3, :3]
    x, y, z, w = viz._quaternions(R).T
    rebuilt = np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)
    assert np.allclose(rebuilt, R, atol=1e-12)


def test_keep_status_keeps_s_and_takes_the_closest_t():
    """The rule of a Cartesian motion and a Cartesian jog, in kuka alone: same S, nearest solution."""
    start = np.array([0.0, -90, 90, 0, 90, 300.0])         # A6 past 180: its twin a turn away is -60
    pose = kuka.forward(start) + [0, 150, -100, 0, 0, 0]
    end = kuka.keep_status(pose, start)
    sols = kuka.inverse(pose)
    S = kuka.status_turn(start)[0]
    same = sols[kuka.status_turn(sols)[0] == S]
    assert kuka.status_turn(end)[0] == S and len(same) > 1 and np.allclose(kuka.forward(end), pose, atol=1e-6)
    assert end[5] > 180.0                                      # not the twin at A6 - 360
    assert np.allclose(end, kuka.closest(same, start))
    with pytest.raises(kuka.Unreachable):
        kuka.keep_status(kuka.forward(start) + [1500, 0, 0, 0, 0, 0], start)


def test_keep_status_names_the_branch_it_cannot_keep():
    start = np.array([150.0, -90, 90, 0, 45, 0])
    pose = kuka.forward(start)
    r = np.hypot(*pose[:2])
    pose[:2] = r * np.cos(np.radians(165)), r * np.sin(np.radians(165))    # A1 would pass -155
    with pytest.raises(kuka.KinematicsError, match="no solution with S 2 .*A1 = -161.007 deg"):
        kuka.keep_status(pose, start)


def test_a_program_planned_by_the_controller_model_animates():
    from kr5lib.krl.program import Program
    s = Program("ANIM").home(HOME).ptp([40, -80, 100, 0, 30, 0], vel_pct=100).plan()
    view = viz.View().robot(HOME).animate(s.t, s.axes)
    anim = [c for c in commands(view) if c["type"] == "set_animation"]
    assert len(anim) == 1 and ("o", "/kr5_trace") in view._cmds
    assert np.allclose(s.axes[-1], [40, -80, 100, 0, 30, 0])
    assert view._anim["end"] == pytest.approx(s.t[-1], abs=0.05)   # thinned to 25 frames/s, ends at the end


# --- in a real browser -------------------------------------------------------------------------

def orange(png, box=None):
    """Pixels of KUKA orange (the robot) in the screenshot, optionally within box (l, t, r, b)."""
    a = np.asarray(Image.open(png).convert("RGB"), dtype=int)
    if box:
        a = a[box[1]:box[3], box[0]:box[2]]
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    return int(np.sum((r > 170) & (g > 40) & (g < 150) & (b < 70)))


def red(png):
    """Pixels of the red limit ring: strong red with green and blue alike (orange has no blue)."""
    a = np.asarray(Image.open(png).convert("RGB"), dtype=int)
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    return int(np.sum((r > 150) & (g < 110) & (b > 25) & (np.abs(g - b) < 30)))


def centroid_x(png):
    a = np.asarray(Image.open(png).convert("RGB"), dtype=int)
    m = (a[..., 0] > 170) & (a[..., 1] > 40) & (a[..., 1] < 150) & (a[..., 2] < 70)
    return float(np.nonzero(m)[1].mean())


PANE = 300         # px height of each view on the test page
PAGE_W = 900


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """One notebook-like page with four views, rendered once: the first carries meshcat's script,
    the others only their scenes; the fourth is moved afterwards by a live push, as the page
    channel does. Returns {name: cropped screenshot path} and the page's HTML."""
    out = tmp_path_factory.mktemp("page")
    viz.reset_page()
    views = {
        "home": viz.View(height=PANE).robot(HOME),
        "empty": viz.View(height=PANE),
        "violation": viz.View(height=PANE).robot([0, -90, 90, 0, -135, 0]).camera((1500, -1600, 1500), (750, 0, 950)),
        "pushed": viz.View(height=PANE).robot(HOME),
        "animated": viz.View(height=PANE).robot(HOME).animate([0, 1], [HOME, [40, -80, 100, 0, 30, 0]]),
        "asked": viz.View(height=PANE).robot(HOME).animate([0, 1], [HOME, [40, -80, 100, 0, 30, 0]], controls=True),
        "labels": viz.View(height=PANE, grid=False).frames([np.eye(4), np.eye(4)], ["6 (alpha5 = -90)", "6 (as printed)"],
                                                           scale_mm=120).camera((1300, -1200, 1500), (0, 0, 0)),
    }
    fragments = [v._repr_html_() for v in views.values()]       # "home" carries the script
    # On the page the "pushed" view comes first, above the output that carries the script
    # (its cell was run later): it has to wait for the script and start when it arrives.
    order = ["pushed", "home", "empty", "violation", "animated", "asked", "labels", "pushed again"]
    by_name = dict(zip(views, fragments))
    by_name["pushed again"] = views["pushed"].html()              # the same view displayed a second time
    moved = viz.View().robot([80, -90, 90, 0, 0, 0])
    push = viz._PUSH_JS.replace("__ID__", views["pushed"].id).replace(
        "__CMDS__", json.dumps([base64.b64encode(p).decode() for k, p in moved._cmds.items()
                                if k[0] == "t" and k[1].startswith("/kr5/")]))
    html = ("<!DOCTYPE html><html><body style='margin:0'>"
            + "".join(f"<div style='height:{PANE}px'>{by_name[n]}</div>" for n in order)
            + f"<script>{push}</script></body></html>")
    path = out / "page.html"
    path.write_text(html, encoding="utf-8")
    # one DevTools page with every view in sight: each view drawn (its animation paused where it is:
    # what these checks look at stands still), then one screenshot of the window
    from test_site import Page, wait_drawn

    shown = Page(width=PAGE_W, height=PANE * len(order))
    try:
        shown.open(path.resolve().as_uri(), settle_s=0.0)
        for k in range(len(order)):
            wait_drawn(shown, k, timeout_s=120)
        png = out / "page.png"
        shown.screenshot({"x": 0, "y": 0, "width": PAGE_W, "height": PANE * len(order)}).save(png)
    finally:
        shown.close()
    crops = {}
    for k, name in enumerate(order):
        crops[name] = out / f"{name}.png"
        Image.open(png).crop((0, k * PANE + 2, PAGE_W, (k + 1) * PANE - 2)).save(crops[name])
    return crops, fragments


@pytest.mark.browser
def test_robot_is_on_the_screenshot_in_the_middle(page):
    shots, _ = page
    middle = (250, 20, 650, 280)
    assert orange(shots["home"], middle) > 3000, "the robot is not where the camera looks"
    assert orange(shots["empty"]) < 50, "the check cannot tell an empty scene from the robot"


@pytest.mark.browser
def test_robot_is_upright_on_the_screenshot(page):
    shots, _ = page
    a = np.asarray(Image.open(shots["home"]).convert("RGB"), dtype=int)
    grey_base = (np.abs(a[..., 0] - a[..., 1]) < 12) & (a[..., 0] < 110) & (a[..., 2] < 120)
    orange_rows = np.nonzero((a[..., 0] > 170) & (a[..., 1] < 150) & (a[..., 2] < 70))[0]
    base_rows = np.nonzero(grey_base[:, 250:650])[0]
    assert len(base_rows) > 100 and base_rows.mean() > orange_rows.mean(), "the base should be below the arm"


@pytest.mark.browser
def test_limit_violation_shows_red(page):
    shots, _ = page
    assert red(shots["violation"]) > 200
    assert red(shots["home"]) < 30


@pytest.mark.browser
def test_views_share_one_script_and_a_live_push_moves_the_robot(page):
    shots, fragments = page
    marker = "(function(define, module, exports){"
    assert [f.count(marker) for f in fragments] == [1, 0, 0, 0, 0, 0, 0]
    assert orange(shots["pushed"]) > 1500
    # the pushed A1 = +80 deg turns the arm clockwise seen from above, to -y: the camera's left
    assert centroid_x(shots["pushed"]) < centroid_x(shots["home"]) - 20


@pytest.mark.browser
def test_a_view_shown_twice_draws_twice_and_a_push_moves_both(page):
    """Each display of a view has its own pane and viewer (no element id twice in the page), and
    the live channel's push reaches every display of the view."""
    shots, _ = page
    assert orange(shots["pushed again"]) > 1500, "the second display of a view is blank"
    assert abs(centroid_x(shots["pushed again"]) - centroid_x(shots["pushed"])) < 3


def notebook_env(tmp):
    env = dict(os.environ, MPLBACKEND="Agg", PYDEVD_DISABLE_FILE_VALIDATION="1")
    for var in ("JUPYTER_CONFIG_DIR", "JUPYTER_DATA_DIR", "JUPYTER_RUNTIME_DIR", "IPYTHONDIR", "MPLCONFIGDIR"):
        env[var] = str(tmp / var.lower())
        Path(env[var]).mkdir(parents=True, exist_ok=True)
    return env


@pytest.mark.browser
@pytest.mark.notebooks
def test_html_export_of_an_executed_notebook_shows_its_views(tmp_path):
    from nbclient import NotebookClient
    from nbconvert import HTMLExporter

    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("from kr5lib import viz\nviz.show([0, -90, 90, 0, 0, 0], height=280)"),
                nbformat.v4.new_code_cell("viz.View(height=280).robot([0, -60, 60, 0, 45, 0])")]
    env = notebook_env(tmp_path)
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        NotebookClient(nb, timeout=60, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    # viz.show() as a cell's last expression displays its view once, not twice
    views = [sum("kr5-view" in o.get("data", {}).get("text/html", "") for o in c.outputs) for c in nb.cells]
    assert views == [1, 1]
    body, _ = HTMLExporter(template_name="lab").from_notebook_node(nb)
    assert body.count("(function(define, module, exports){") == 1    # the viewer script once
    page = tmp_path / "export.html"
    page.write_text(body, encoding="utf-8")
    png = browser.screenshot(page, tmp_path / "export.png", width=900, height=900, budget_ms=10000)
    assert orange(png) > 2000, f"no robot on the exported page ({png})"


@pytest.mark.notebooks
def test_no_viewer_server_outlives_its_kernel_under_nbval(tmp_path):
    mark = uuid.uuid4().hex
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(
        "import os\nfrom kr5lib import viz\nview = viz.View().robot()\nurl = view.serve()\n"
        "open(os.environ['KR5_VIEWER_PID'], 'w').write(str(view.server.pid))\nview")]
    path = tmp_path / "live_view.ipynb"
    nbformat.write(nb, path)
    env = notebook_env(tmp_path)
    env.update(KR5_VIEW_MARK=mark, KR5_VIEWER_PID=str(tmp_path / "pid"))
    proc = subprocess.run([sys.executable, "-m", "pytest", "--nbval-lax", "-q", "-p", "no:cacheprovider",
                           "-o", "addopts=", str(path)], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    pid = int((tmp_path / "pid").read_text())
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        left = [p for p in _marked(mark) if p.status() != psutil.STATUS_ZOMBIE]
        if not left:
            break
        time.sleep(0.2)
    assert not left, f"still running after nbval: {[(p.pid, p.cmdline()[:3]) for p in left]}"
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE


def _marked(mark):
    found = []
    for p in psutil.process_iter(["pid"]):
        try:
            if p.environ().get("KR5_VIEW_MARK") == mark:
                found.append(p)
        except (psutil.Error, OSError):
            continue
    return found


def test_several_robots_share_their_meshes_in_the_page():
    one = viz.View().robot()
    eight = viz.solutions([HOME] * 8, labels=list("abcdefgh"), display=False)
    assert eight.size_bytes() < one.size_bytes() + 150_000
    page = eight.html()
    assert page.count('"op": "clone"') == 8 * len(model.LINK_NAMES)


def test_solutions_view_places_a_robot_per_solution_and_skips_missing_branches():
    pose = kuka.forward([20, -70, 100, 30, 40, 60])
    sols = kuka.inverse_batch(pose[None])[0]
    sols[3] = np.nan
    view = viz.solutions(sols, target_pose_mm=pose, display=False)
    assert sorted(view._robots) == sorted(f"sol{k}" for k in range(8) if k != 3)
    for k in (0, 2, 5):      # each robot's flange meets its copy of the target
        off = view._robots[f"sol{k}"][:3, 3] * 1000
        flange = model.flange_matrix(sols[k])[:3, 3] + off
        target = transform_of(view, f"/targets/sol{k}")[:3, 3] * 1000
        assert np.allclose(flange, target, atol=1e-6)


def test_each_solution_label_stands_above_its_own_robot_and_writes_s_t_as_krl():
    pose = kuka.forward([20, -70, 100, 30, 40, 60])
    sols = kuka.inverse_batch(pose[None])[0]
    view = viz.solutions(sols, display=False)
    tops = model.link_frames(sols)[..., 2, 3].max(axis=1)
    S, T = kuka.status_turn(sols)
    for k in range(8):
        label = [umsgpack.unpackb(p) for key, p in view._cmds.items() if key == ("o", f"/labels/sol{k}")][0]
        at = np.array(label["object"]["object"]["matrix"]).reshape(4, 4).T[:3, 3]
        off = view._robots[f"sol{k}"][:3, 3]
        assert np.allclose(at[:2], off[:2]) and tops[k] + 0.1 < at[2] < tops[k] + 0.3   # just above its own robot
        text = view._labels[("o", f"/labels/sol{k}")]["text"]
        assert re.fullmatch(r"S 'B[01]{3}'\nT 'B[01]{6}'", text), text        # binary as in the tables, not "T 62"
        assert text == f"S {kuka.format_status(S[k])}\nT {kuka.format_turn(T[k])}"
    # the camera looks from the front (+x) and above: rows stand one behind the other, columns side by side
    cam = np.array([c["value"] for c in commands(view) if c["type"] == "set_property"
                    and c["path"] == "/Cameras/default/rotated/<object>" and c["property"] == "position"][-1])
    xs = sorted({round(float(view._robots[f"sol{k}"][0, 3]), 6) for k in range(8)})
    assert len(xs) == 2 and cam[0] > max(xs) + 3 and cam[1] > 3


def test_dh_frames_sit_on_the_robot():
    from kr5lib import dh

    q = [20.0, -70.0, 100.0, 30.0, 40.0, 60.0]
    view = viz.View().robot(q).dh_frames(q)
    F = dh.KR5_ARC.frames(kuka.axes_to_dh(q))
    for i in range(7):
        assert np.allclose(transform_of(view, f"/dh/{i}"), F[i], atol=1e-12)
    # the DH wrist centre (frame 4 and 5 origin) is where the robot's wrist link turns about A5
    assert np.allclose(F[5, :3, 3], transform_of(view, "/kr5/wrist")[:3, 3], atol=1e-9)
    # a stick from each frame origin to the next, except 4 -> 5 which share the wrist centre
    sticks = sorted(k[1] for k in view._cmds if k[0] == "o" and k[1].startswith("/dh_links/"))
    assert sticks == [f"/dh_links/{i}" for i in (1, 2, 3, 4, 6)]


def test_points_carry_their_colours():
    P = np.random.default_rng(2).uniform(-1000, 1000, (30, 3))
    C = np.random.default_rng(3).uniform(0, 1, (30, 3))
    obj = [c for c in commands(viz.View().points(P, C)) if c.get("path") == "/meshcat/points"][0]["object"]
    attrs = obj["geometries"][0]["data"]["attributes"]
    pos = np.frombuffer(attrs["position"]["array"].data, np.float32).reshape(30, 3)
    col = np.frombuffer(attrs["color"]["array"].data, np.float32).reshape(30, 3)
    assert np.allclose(pos, P / 1000, atol=1e-6) and np.allclose(col, C, atol=1e-6)


def test_live_server_follows_the_view_and_stops():
    view = viz.View().robot()
    url = view.serve()
    assert url.startswith("http://127.0.0.1:")
    server = view.server
    try:
        view.set_axes([30, -80, 100, 0, 20, 0])
        assert server.alive()
        server._socket.send(b"get_scene")                  # the server's own record of the scene
        scene = server._socket.recv().decode()
        assert scene.count("handle_command_bytearray") >= 2 * len(model.LINK_NAMES)
    finally:
        server.stop()
    assert not server.alive()
    view.set_axes(HOME)                                    # a stopped server is skipped, not waited for


def test_a_slider_move_pushes_one_script_with_the_new_transforms_to_its_view(monkeypatch):
    sent = []

    class FakeChannel:
        out = None

        def send(self, view_id, packed_list, readout=None):
            sent.append((view_id, [umsgpack.unpackb(p) for p in packed_list], readout))

    import ipywidgets

    fake = FakeChannel()
    fake.out = ipywidgets.Output()
    monkeypatch.setattr(viz, "_page_channel", lambda: fake)
    view, box = viz.jog(HOME)
    box.children[2].value = 120.0                           # A3
    assert len(sent) == 1
    view_id, cmds, readout = sent[0]
    assert view_id == view.id
    from kr5lib import kuka
    x, y, z = kuka.forward([0, -90, 120, 0, 0, 0])[:3]
    assert readout.splitlines()[0] == f"X {x:6.1f}  Y {y:6.1f}  Z {z:6.1f} mm"
    assert readout.splitlines()[2] == "S 'B010'  T 'B000010'"        # KRL's binary form, as in the tables
    assert fake.out in box.children                                   # the box carries its channel
    moved = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in cmds if c["type"] == "set_transform"}
    T = model.link_frames([0, -90, 120, 0, 0, 0])
    for k, link in enumerate(model.LINK_NAMES):
        assert np.allclose(moved[f"/meshcat/kr5/{link}"], T[k], atol=1e-12)
    assert sum(c["type"] == "set_property" for c in cmds) == 6     # the six limit rings, all off
    F = dh.KR5_ARC.frames(kuka.axes_to_dh([0, -90, 120, 0, 0, 0]))   # the (hidden) DH frames follow
    assert np.allclose(moved["/meshcat/kr5_dh/6"][:3, 3], F[6, :3, 3], atol=1e-9)


@pytest.mark.parametrize("link", model.LINK_NAMES)
def test_indexed_geometry_is_the_committed_stl(link):
    from kr5lib import meshes

    g = viz._link_geometry(link)["data"]
    vertices = np.frombuffer(g["attributes"]["position"]["array"].data, "<f4").reshape(-1, 3)
    dtype = "<u2" if g["index"]["type"] == "Uint16Array" else "<u4"
    index = np.frombuffer(g["index"]["array"].data, dtype).reshape(-1, 3)
    assert np.array_equal(vertices[index], meshes.read_stl(model.MESH_DIR / f"{link}.stl"))


@pytest.mark.browser
def test_frame_labels_are_readable_and_do_not_overlap(page):
    """Two long labels of frames at one point (like 4 and 5 at the wrist centre): each is drawn
    as text about 15 px high, one above the other, not shrunk to fit meshcat's 256 px square."""
    shots, _ = page
    a = np.asarray(Image.open(shots["labels"]).convert("RGB"), dtype=int)[30:]     # below the panel bar
    dark = a.max(axis=2) < 90                                                       # the text, not the axes
    rows = np.flatnonzero(dark.sum(axis=1) > 3)
    cols = np.flatnonzero(dark.any(axis=0))
    assert len(rows) and cols.max() - cols.min() > 90, "no label text as wide as its words"
    bands = np.split(rows, np.flatnonzero(np.diff(rows) > 2) + 1)                   # lines of text
    tall = [b for b in bands if b[-1] - b[0] >= 8]
    assert len(tall) >= 2, f"expected two lines of text, one per label, got heights {[b[-1] - b[0] for b in bands]}"
    # their boxes (light, drawn pad 5 px around the text) stand apart: text lines at least 18 px apart
    gaps = [b[0] - a[-1] for a, b in zip(tall, tall[1:])]
    assert min(gaps) >= 18, f"stacked labels nearly touch: {gaps} px between their lines of text"


@pytest.mark.browser
def test_the_control_panel_stays_folded_unless_asked_for(page):
    shots, _ = page

    def dark_panel(png):   # meshcat's control panel is near-black, top right
        a = np.asarray(Image.open(png).convert("RGB"), dtype=int)[:, PAGE_W - 240:]
        return int(np.sum(a.max(axis=2) < 40))

    folded = dark_panel(shots["home"])                      # the "Open Controls" bar only
    assert folded > 0 and dark_panel(shots["animated"]) < 1.5 * folded
    assert dark_panel(shots["asked"]) > 10 * folded


def test_delete_removes_a_robot_and_its_commands():
    view = viz.View().robot(HOME).robot(HOME, name="other", offset_mm=(0, 1500, 0))
    view.delete("/other")
    assert "other" not in view._robots
    assert not [k for k in view._cmds if k[1].startswith("/other/")]
    with pytest.raises(KeyError, match="no robot named 'other'"):
        view.set_axes(HOME, name="other")
    assert transform_of(view, "/kr5/wrist") is not None       # the first robot stays


def test_the_script_goes_again_when_the_cell_that_carried_it_runs_again_or_is_deleted(monkeypatch):
    marker = "(function(define, module, exports){"
    request = {"cell": "c1", "deleted": [], "run": 1}
    monkeypatch.setattr(viz, "_cell_of_request", lambda: (request["cell"], request["deleted"]))
    monkeypatch.setattr(viz, "_execution_count", lambda: request["run"])
    viz.reset_page()
    assert marker in viz.View().robot()._repr_html_()                  # cell c1, first view
    assert marker not in viz.View().robot()._repr_html_()              # a second view in c1
    request.update(cell="c2", run=2)
    assert marker not in viz.View().robot()._repr_html_()              # another cell
    request.update(cell="c1", run=3)
    assert marker in viz.View().robot()._repr_html_()                  # c1 again: its output is replaced
    request.update(cell="c4", run=4, deleted=["c1"])
    assert marker in viz.View().robot()._repr_html_()                  # c1 deleted
    request.update(cell="c5", run=5, deleted=[])
    assert marker not in viz.View().robot()._repr_html_()
    viz.reset_page()


# --- where the robots and labels of a solutions view land on screen ----------------------------------

def eight_solutions():
    pose = kuka.forward([20, -70, 100, 30, 40, 60])
    return pose, kuka.inverse_batch(pose[None])[0]


def six_moved():
    return [np.asarray(HOME) + 40.0 * np.eye(6)[i] for i in range(6)]


LAYOUTS = {"ch04 eight": (lambda: eight_solutions()[1], {}),
           "ch01 six from the side": (six_moved, {"columns": 3, "view_from_deg": -60}),
           "ch04 narrow pane": (lambda: eight_solutions()[1], {"width_px": 700, "height_px": 640}),
           "ch04 wide pane": (lambda: eight_solutions()[1], {"width_px": 1100, "height_px": 640}),
           "ch04 three columns, three-line labels, from the side": (
               lambda: eight_solutions()[1],
               {"columns": 3, "height_px": 900, "view_from_deg": -60,
                "label_texts": ["S 'B010'\nA1 -150  A3 -5\nA5 -60"] * 8}),
           "ch04 three columns at 1100 px": (
               lambda: eight_solutions()[1],
               {"columns": 3, "height_px": 900, "view_from_deg": -60, "width_px": 1100,
                "label_texts": ["S 'B010'\nA1 -150  A3 -5\nA5 -60"] * 8})}


def boxes_touch(a, b, gap=0.0):
    return a[0] < b[2] + gap and b[0] < a[2] + gap and a[1] < b[3] + gap and b[1] < a[3] + gap


@pytest.mark.parametrize("case", LAYOUTS)
def test_no_label_of_a_solutions_view_covers_another_robot_and_each_stands_on_its_own(case):
    make, kw = LAYOUTS[case]
    Q = np.asarray(make())
    lay = layout.solutions_layout(Q, **kw)
    robots, labels = lay["robot_px"], lay["label_px"]
    width, height = kw.get("width_px", layout.NARROWEST_PX), kw.get("height_px", 640)
    for i in range(len(Q)):
        for j in range(len(Q)):
            if i != j:
                assert not boxes_touch(labels[i], robots[j], gap=8.0), f"label {i} on robot {j}"
                assert not boxes_touch(labels[i], labels[j]), f"labels {i} and {j} overlap"
        # on its own robot: just above its top (within 60 px), and across its middle
        assert 0 <= robots[i][1] - labels[i][3] <= 60, (i, robots[i], labels[i])
        assert labels[i][0] < (robots[i][0] + robots[i][2]) / 2 < labels[i][2]
    every = np.concatenate([robots, labels])
    assert every[:, :2].min() >= 0 and every[:, 2].max() <= width and every[:, 3].max() <= height, "off the pane"
    fill = max((every[:, 2].max() - every[:, 0].min()) / width, (every[:, 3].max() - every[:, 1].min()) / height)
    assert fill > 0.75, f"the picture leaves the pane empty ({fill:.2f})"


def test_the_overlap_check_sees_a_label_on_the_base_behind_it():
    """The layout's own check, fed the old picture (rows 2 m apart, labels above the highest
    robot of all, from the front), finds front labels on the back row's bases."""
    Q = eight_solutions()[1]
    offsets = np.array([[(r - 0.5) * 2000.0, (c - 1.5) * 2000.0, 0.0] for r, c in (divmod(k, 4) for k in range(8))])
    eye, aim = np.array([9000.0, 0, 6000.0]), np.array([0.0, 0, 500.0])
    top = model.link_frames(Q)[..., 2, 3].max() * 1000 + 300
    robots = [layout.project(layout.robot_points_mm(q, off), eye, aim, 24.0, 960, 640) for q, off in zip(Q, offsets)]
    robots = np.array([[*uv.min(0), *uv.max(0)] for uv in robots])
    foot = layout.project(offsets + [0, 0, top], eye, aim, 24.0, 960, 640)
    labels = np.stack([foot[:, 0] - 56, foot[:, 1] - 43, foot[:, 0] + 56, foot[:, 1]], -1)
    assert any(layout.overlap(labels[i], robots[j]) for i in range(4, 8) for j in range(4) if i != j)


def test_project_puts_the_camera_target_in_the_middle_and_z_up():
    uv = layout.project([[0, 0, 0], [0, 0, 500], [0, 500, 0]], (3000, 0, 1000), (0, 0, 0), 30.0, 800, 600)
    assert np.allclose(uv[0], [400, 300])
    assert uv[1][1] < 300 and uv[2][0] > 400            # up is up on screen, +y to the right from +x


@pytest.mark.browser
def test_the_solutions_view_draws_labels_and_robots_where_its_layout_says(tmp_path):
    """The layout's screen boxes hold in a real browser: the orange robot (solution 0) and the
    text of every label lie inside their computed boxes, with the camera the page takes for its width."""
    sols = eight_solutions()[1]
    viz.reset_page()
    view = viz.solutions(sols, height=640, display=False)          # no target frames: their red is not the robot
    lay = layout.solutions_layout(sols, height_px=640, width_px=900)   # placed for 600 px, the camera for 900
    page = tmp_path / "sol.html"
    page.write_text(view.html(standalone=True), encoding="utf-8")
    png = browser.screenshot(page, tmp_path / "sol.png", width=900, height=640)
    a = np.asarray(Image.open(png).convert("RGB"), dtype=int)
    rr, g, bb = a[..., 0], a[..., 1], a[..., 2]
    m = (rr > 175) & (g > 0.2 * rr) & (g < 0.55 * rr) & (bb < 0.25 * rr)   # orange, not the yellow one's shade
    m[:30] = False                                                  # the control bar
    v, u = np.nonzero(m)
    l, t, r, b = lay["robot_px"][0]
    inside = (u >= l - 12) & (u <= r + 12) & (v >= t - 12) & (v <= b + 12)
    assert len(u) > 300 and inside.mean() > 0.97, (len(u), inside.mean(), (l, t, r, b), png)

    def box(k):
        l, t, r, b = lay["label_px"][k]
        inside = np.zeros(a.shape[:2], bool)
        inside[max(int(t) - 10, 0):int(b) + 10, max(int(l) - 10, 0):int(r) + 10] = True
        return inside

    for k in range(8):
        rgb = np.array([int(170 * c) for c in viz._PALETTE[k]])
        text = np.abs(a - rgb).max(axis=2) < 14
        assert text[box(k)].sum() > 40, f"no text of label {k} in its box"
        for j in range(8):                                          # and not in the place of another
            assert j == k or text[box(j) & ~box(k)].sum() < 15, f"text of label {k} in the box of {j}"
