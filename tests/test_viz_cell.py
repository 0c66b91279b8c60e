"""kr5lib.viz in the work cell: the cell's bodies where kr5lib.cell puts them, the torch on the
flange following set_axes and animate, bodies in contact in red (in time in an animation), the
reach of the table by S, the pendant in the cell, and in headless Chromium: red pixels exactly
when a pose collides."""
import numpy as np
import pytest
import umsgpack
from PIL import Image

from kr5lib import cell, kuka, model, viz

HOME = [0.0, -90.0, 90.0, 0.0, 0.0, 0.0]
RED = list(viz.View.CONTACT_COLOR)


def _cmd(view, key):
    return umsgpack.unpackb(view._cmds[key])


def transform_of(view, path):
    return np.array(_cmd(view, ("t", path))["matrix"]).reshape(4, 4).T


def color_of(view, path):
    """The colour a set_property gave the object at path, or None if none did."""
    key = ("p", path + "/<object>", "color")
    return _cmd(view, key)["value"] if key in view._cmds else None


def positions_of(view, path):
    """The vertices (n, 3) of the geometry set at path (m, in its own frame)."""
    g = _cmd(view, ("o", path))["object"]["geometries"][0]["data"]["attributes"]["position"]
    assert g["itemSize"] == 3
    return np.frombuffer(g["array"].data, dtype="<f4").reshape(-1, 3)      # x y z x y z ...


def _pose_of_tcp(z_mm):
    sols = kuka.inverse([1100, -300, z_mm, 0, 90, 0], tool=cell.TORCH_TOOL)
    return kuka.closest(sols, np.array(HOME))


CLEAR = _pose_of_tcp(500.0)        # the wire 100 mm above the table, pointing down
COLLIDING = _pose_of_tcp(380.0)    # the wire's tip 20 mm into the table top, the nozzle 5 mm
#: what the torch puts into the table at COLLIDING: the nozzle and the 15 mm of wire out of it
INTO_THE_TABLE = {("nozzle", "table"), ("wire", "table"), ("wire_tip", "table")}
TORCH_RED = ["/kr5/tool/nozzle", "/kr5/tool/wire", "/kr5/tool/wire_tip"]


@pytest.fixture(scope="module")
def c():
    return cell.load()


def test_the_two_poses_are_what_the_tests_take_them_for(c):
    assert c.touching(CLEAR) == set()
    assert c.touching(COLLIDING) == {"nozzle", "wire", "wire_tip", "table"}


# --- the cell's bodies -------------------------------------------------------------------------

def test_cell_bodies_are_in_the_scene_where_the_cell_has_them(c):
    v = viz.View().cell(c)
    visuals = {b: T for b, _, _, frame, T in c.visuals() if frame == -1}
    assert sorted(v._cells["cell"]) == sorted(visuals) == ["fixture", "floor", "table", "workpiece"]
    for body, T in visuals.items():
        np.testing.assert_allclose(transform_of(v, f"/cell/{body}"), T, atol=1e-12)
        # the mesh drawn spans the box of the body's collision pieces (the floor: its plate's top)
        P = positions_of(v, f"/cell/{body}") @ T[:3, :3].T + T[:3, 3]
        k = [i for i, (b, _, _) in enumerate(c._pieces) if c.bodies[b].name == body]
        if body == "floor":
            assert abs(P[:, 2].max()) < 1e-6
        else:
            np.testing.assert_allclose(P.min(0), c._wlo[k].min(0), atol=1e-5)
            np.testing.assert_allclose(P.max(0), c._whi[k].max(0), atol=1e-5)


def test_a_moved_body_is_drawn_moved(c):
    moved = c.moved("workpiece", (0, 50, 0))
    v = viz.View().cell(moved)
    assert transform_of(v, "/cell/workpiece")[1, 3] == pytest.approx(0.05)
    assert transform_of(v, "/cell/table")[1, 3] == 0.0


def test_seams_run_between_the_cells_seam_frames(c):
    v = viz.View().cell(c)
    lines = [positions_of(v, f"/cell/seams/{k}") for k in range(2)]
    straight = next(P for P in lines if len(P) == 2)
    np.testing.assert_allclose(straight, [c.frames["seam_start"][:3, 3], c.frames["seam_end"][:3, 3]], atol=1e-6)
    ring = next(P for P in lines if len(P) > 2)
    centre = c.frames["pipe_seam_centre"][:3, 3]
    np.testing.assert_allclose(np.linalg.norm(ring - centre, axis=1), 0.04, atol=1e-6)
    np.testing.assert_allclose(ring[:, 2], centre[2], atol=1e-6)
    assert ("o", "/cell/seams/0") not in viz.View().cell(c, seams=False)._cmds


def test_cell_colours_read(c):
    v = viz.View().cell(c)
    col = {b: _cmd(v, ("o", f"/cell/{b}"))["object"]["materials"][0]["color"] for b in v._cells["cell"]}
    light = lambda rgb: sum((rgb >> s) & 255 for s in (16, 8, 0)) / 3        # noqa: E731
    assert light(col["floor"]) > light(col["table"]) > light(col["fixture"])
    assert len(set(col.values())) == 4


# --- the torch on the flange ---------------------------------------------------------------------

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_torch_and_tcp_follow_set_axes(seed):
    q = np.random.default_rng(seed).uniform(*model.LIMITS_DEG.T)
    v = viz.View().robot(HOME, torch=True, tcp=True)
    v.set_axes(q)
    flange = kuka.forward_matrix(q)
    flange[:3, 3] /= 1000.0
    for body in ("torch", "nozzle"):
        np.testing.assert_allclose(transform_of(v, f"/kr5/tool/{body}"), flange, atol=1e-9)
    tcp = kuka.pose_to_matrix(kuka.forward(q, tool=cell.TORCH_TOOL))
    tcp[:3, 3] /= 1000.0
    np.testing.assert_allclose(transform_of(v, "/kr5/tcp"), tcp, atol=1e-9)


def test_torch_follows_an_offset_robot_and_an_animation():
    q1 = np.array([40.0, -80.0, 100.0, 20.0, 30.0, 50.0])
    v = viz.View().robot(HOME, torch=True, tcp=True, offset_mm=(0, 500, 0))
    v.animate([0.0, 1.0], [HOME, q1])
    clip = next(a for a in _cmd(v, ("a",))["animations"] if a["path"] == "/meshcat/kr5/tcp")["clip"]
    pos = np.array(clip["tracks"][0]["keys"][-1]["value"])
    expect = kuka.forward(q1, tool=cell.TORCH_TOOL)[:3] + [0, 500, 0]
    np.testing.assert_allclose(pos * 1000.0, expect, atol=0.05)      # float32 keyframes
    assert any(a["path"] == "/meshcat/kr5/tool/nozzle" for a in _cmd(v, ("a",))["animations"])


def test_no_tool_no_tool_parts_and_a_bad_tool_names_its_file(tmp_path):
    v = viz.View().robot()
    assert not any(k[1].startswith("/kr5/tool") for k in v._cmds)
    with pytest.raises(FileNotFoundError, match="nothere.urdf"):
        v.tool(tmp_path / "nothere.urdf")
    with pytest.raises(KeyError, match="no robot named 'r2'"):
        v.tool(name="r2")


def test_readout_gives_the_tcp_with_a_tool():
    v = viz.View().robot(HOME, torch=True).readout(tool=cell.TORCH_TOOL)
    assert v.readout_text().splitlines()[0].split() == ["X", "1265.0", "Y", "0.0", "Z", "970.0", "mm"]
    assert viz.View().robot(HOME).readout().readout_text().split()[1] == "915.0"


# --- contacts ------------------------------------------------------------------------------------

def test_contacts_colour_exactly_the_bodies_of_the_hits(c):
    t = np.linspace(0.0, 1.0, 21)
    q = CLEAR + np.outer(np.clip(2 * t - 0.5, 0, 1), COLLIDING - CLEAR)
    hits = c.collisions(q, t)
    assert hits and {(h.body_a, h.body_b) for h in hits} == INTO_THE_TABLE
    v = viz.View().robot(COLLIDING, torch=True).cell(c).contacts(hits)
    assert sorted(v._red) == ["/cell/table"] + TORCH_RED
    for path in ["/cell/table"] + TORCH_RED:
        assert color_of(v, path)[:3] == pytest.approx(RED)
    for path in ["/cell/floor", "/cell/workpiece", "/cell/fixture", "/kr5/tool/torch"] + \
            [f"/kr5/{link}" for link in model.LINK_NAMES]:
        assert color_of(v, path) is None, path
    # a new set replaces the old: the table gets its grey back
    v.contacts(c.touching([0, -180, -15, 0, 0, 0]))
    assert sorted(v._red) == ["/kr5/arm", "/kr5/column"]
    assert color_of(v, "/cell/table")[:3] == pytest.approx(v.CELL_COLORS["table"])
    for path in TORCH_RED:
        assert color_of(v, path)[:3] != pytest.approx(RED)
    v.contacts(())
    assert v._red == {} and color_of(v, "/kr5/arm")[:3] == pytest.approx(model.link_color("arm")[:3])


def test_contacts_name_a_body_the_view_does_not_have(c):
    v = viz.View().robot(COLLIDING)                     # no torch, no cell drawn
    with pytest.raises(KeyError, match="no body 'nozzle'"):
        v.contacts(c.touching(COLLIDING))
    assert v._red == {}                                # nothing half-coloured


def test_contacts_in_an_animation_show_at_the_hits_times(c):
    t = np.linspace(0.0, 2.0, 41)
    q = CLEAR + np.outer(np.sin(np.pi * t / 2.0) ** 2, COLLIDING - CLEAR)   # down, in, and back up
    hits = c.collisions(q, t)
    assert sorted((h.body_a, h.body_b) for h in hits) == sorted(INTO_THE_TABLE)   # one hit per pair
    v = viz.View().robot(CLEAR, torch=True).cell(c).animate(t, q).contacts(hits)
    clips = {a["path"]: a["clip"] for a in _cmd(v, ("a",))["animations"]}
    # each torch body is red through its own hit, the table through all three (the wire's tip goes
    # in first and comes out last)
    spans = {f"/kr5/tool/{h.body_a}/hit": (h.t_start_s, h.t_end_s) for h in hits}
    spans["/cell/table/hit"] = (min(h.t_start_s for h in hits), max(h.t_end_s for h in hits))
    assert spans["/cell/table/hit"] == spans["/kr5/tool/wire_tip/hit"] != spans["/kr5/tool/nozzle/hit"]
    for path, (t_start, t_end) in spans.items():
        keys = clips["/meshcat" + path]["tracks"][0]["keys"]
        assert [k["value"] for k in keys] == [False, True, False]
        assert keys[1]["time"] == pytest.approx(t_start, abs=1e-6)
        assert keys[2]["time"] == pytest.approx(t_end + 1 / 25.0, abs=1e-6)      # one frame at 25 /s
        assert _cmd(v, ("p", path, "visible"))["value"] is False      # hidden until its time
    assert "/meshcat/cell/floor/hit" not in clips and "/meshcat/kr5/tool/torch/hit" not in clips
    assert any(a["path"] == "/meshcat/kr5/base" for a in _cmd(v, ("a",))["animations"])   # the robot still moves
    assert color_of(v, "/cell/table") is None          # the body itself keeps its colour
    # a motion that ends in the hit stays red at its end
    q2, t2 = q[:21], t[:21]
    h2 = c.collisions(q2, t2)
    keys = {a["path"]: a["clip"] for a in _cmd(viz.View().robot(CLEAR, torch=True).cell(c).animate(t2, q2)
                                           .contacts(h2), ("a",))["animations"]}["/meshcat/cell/table/hit"]
    assert [k["value"] for k in keys["tracks"][0]["keys"]] == [False, True]


def red_at_time(view, t):
    """The bodies shown red at time t of the view's animation, read as three.js reads a bool
    track: the value of the last key at or before t (its keys must be in time order)."""
    red = set()
    for a in _cmd(view, ("a",))["animations"]:
        if not a["path"].endswith("/hit"):
            continue
        keys = a["clip"]["tracks"][0]["keys"]
        times = [k["time"] for k in keys]
        assert times == sorted(times), f"{a['path']}: keys out of time order {times}"
        if [k["value"] for k in keys if k["time"] <= t + 1e-6][-1]:      # float32 times
            red.add(a["path"][len("/meshcat"):-len("/hit")])
    return red


def in_contact_at(hits, t):
    return {b for h in hits if h.t_start_s <= t <= h.t_end_s for b in (h.body_a, h.body_b)}


def overlapping_hits(c):
    """A dip into the table and out, and hits whose spans overlap (as a long weld's do: the nozzle
    and the torch each touching the table in stretches that overlap), all over before the end."""
    t = np.linspace(0.0, 2.0, 41)
    q = CLEAR + np.outer(np.sin(np.pi * t / 2.0) ** 2, COLLIDING - CLEAR)
    h = c.collisions(q, t)[0]
    early = cell.Hit(h.t_s, None, h.body_a, h.body_b, h.distance_mm, h.clearance_mm, h.t_start_s,
                     h.t_end_s - 0.2)
    later = cell.Hit(h.t_s, None, "torch", h.body_b, h.distance_mm, h.clearance_mm, h.t_start_s + 0.1,
                     h.t_end_s - 0.1)
    return t, q, [early, h, later]


def test_the_end_frame_of_a_collision_animation_has_no_red_without_a_contact(c):
    t, q, hits = overlapping_hits(c)
    v = viz.View().robot(CLEAR, torch=True).cell(c).animate(t, q).contacts(hits)
    assert red_at_time(v, t[-1]) == set() == in_contact_at(hits, t[-1])
    for ti in t:                                       # and red exactly while (one frame after) a contact lasts
        shown = {p.rsplit("/", 1)[-1] for p in red_at_time(v, ti)}
        assert in_contact_at(hits, ti) <= shown <= in_contact_at(hits, ti) | in_contact_at(hits, ti - 1 / 25.0)
    # a motion that stops in the contact ends red, with exactly the bodies in contact
    q2, t2 = q[:21], t[:21]
    h2 = c.collisions(q2, t2)
    v2 = viz.View().robot(CLEAR, torch=True).cell(c).animate(t2, q2).contacts(h2)
    assert {p.rsplit("/", 1)[-1] for p in red_at_time(v2, t2[-1])} == in_contact_at(h2, t2[-1]) != set()


# --- reach ---------------------------------------------------------------------------------------

def test_reach_view_colours_points_by_status(c):
    r = cell.reach(spacing_mm=100.0, cell=c)
    v = viz.View().cell(c).reach(r)
    g = _cmd(v, ("o", "/reach/points"))["object"]["geometries"][0]["data"]["attributes"]
    cols = np.frombuffer(g["color"]["array"].data, "<f4").reshape(-1, 3)
    none = int((~r.reached.any(-1)).sum())
    assert len(cols) == none + int(r.reached.sum())
    for s_ in range(8):
        n = int(np.all(np.isclose(cols, viz.REACH_COLORS[s_], atol=1e-6), axis=1).sum())
        assert n == int(r.reached[..., s_].sum())
    assert int(np.all(np.isclose(cols, viz.REACH_NONE, atol=1e-6), axis=1).sum()) == none
    shown = {s_ for s_ in range(8) if r.reached[..., s_].any()}
    legend = {k[1].rsplit("/", 1)[1] for k in v._labels if k[1].startswith("/reach/legend/")}
    assert legend == {str(s_) for s_ in shown} | {"none", "title"}
    assert v._labels[("o", "/reach/legend/2")]["text"].startswith("S 2 'B010'")
    w = viz.reach_view(r, cell=c, display=False)
    assert w._cmds[("o", "/reach/points")] == v._cmds[("o", "/reach/points")] and "kr5" in w._robots


# --- the pendant and jog in the cell ------------------------------------------------------------

def test_pendant_panel_in_the_cell_reads_out_the_tcp(c):
    pytest.importorskip("ipywidgets")
    from kr5lib.pendant import Pendant, PendantPanel

    pen = Pendant()
    panel = PendantPanel(pen, cell=c, tool=cell.TORCH_TOOL)
    panel.mode.value = "XYZABC"
    assert [lab.value for lab in panel.values][:3] == ["X =   1265.00", "Y =      0.00", "Z =    970.00"]
    assert sorted(pen.view._cells["cell"]) == ["fixture", "floor", "table", "workpiece"]
    assert ("o", "/kr5/tool/nozzle") in pen.view._cmds
    pen.jog_axis(0, 30.0)
    flange = kuka.forward_matrix(pen.axes)
    flange[:3, 3] /= 1000.0
    np.testing.assert_allclose(transform_of(pen.view, "/kr5/tool/torch"), flange, atol=1e-9)
    assert pen.view.readout_text().split()[1] == f"{kuka.forward(pen.axes, tool=cell.TORCH_TOOL)[0]:.1f}"
    with pytest.raises(ValueError):
        PendantPanel(Pendant(view=False), tool=[1, 2, 3])


def test_a_pendant_replay_into_the_table_shows_the_hit(c):
    pytest.importorskip("ipywidgets")
    from kr5lib.pendant import Pendant, PendantPanel

    pen = Pendant()
    panel = PendantPanel(pen, cell=c, tool=cell.TORCH_TOOL)
    pen._go(CLEAR)
    pen.record("PTP", 50.0)
    panel.replay()
    assert panel.hits == [] and not any(k[0] == "o" and k[1].endswith("/hit") for k in pen.view._cmds)
    pen._go(COLLIDING)
    pen.record("PTP", 50.0)
    panel.replay()
    assert {(h.body_a, h.body_b) for h in panel.hits} == INTO_THE_TABLE
    # the message names the first hit, the wire's tip (the torch's lowest point), and counts the others
    assert "collision: " in pen.message and "wire_tip and table" in pen.message and "(and 2 more)" in pen.message
    clips = {a["path"] for a in _cmd(pen.view, ("a",))["animations"]}
    assert {"/meshcat/cell/table/hit"} | {f"/meshcat{path}/hit" for path in TORCH_RED} <= clips
    assert PendantPanel(Pendant(view=False)).hits == []


def test_jog_in_the_cell_carries_the_torch_and_reads_out_the_tcp(c, monkeypatch):
    pytest.importorskip("ipywidgets")
    monkeypatch.setattr("IPython.display.display", lambda *a, **k: None)
    view, box = viz.jog(HOME, cell=c)
    assert sorted(view._cells["cell"]) == ["fixture", "floor", "table", "workpiece"]
    assert view.readout_text().split()[1] == "1265.0"             # the TCP's X at HOME
    box.children[0].value = 30.0                                  # the A1 slider
    tcp = kuka.pose_to_matrix(kuka.forward([30, -90, 90, 0, 0, 0], tool=cell.TORCH_TOOL))
    tcp[:3, 3] /= 1000.0
    np.testing.assert_allclose(transform_of(view, "/kr5/tcp"), tcp, atol=1e-9)
    bare, _ = viz.jog(HOME)
    assert bare._cells == {} and bare._tools == {} and bare.readout_text().split()[1] == "915.0"


# --- in a real browser ---------------------------------------------------------------------------

def red_pixels(img):
    """Strong red with green and blue alike: the contact colour (the robot's orange and the
    nozzle's copper have far less blue than green)."""
    a = np.asarray(img.convert("RGB"), dtype=int)
    r, g, b = a[..., 0], a[..., 1], a[..., 2]
    return int(np.sum((r > 150) & (g < 90) & (np.abs(g - b) < 30)))


@pytest.fixture(scope="module")
def shown():
    """One headless Chromium for the module's views (tests/test_site.py's Page)."""
    from test_site import Page

    page = Page(width=800, height=500)
    yield page
    page.close()


def drawn(page, view, html, end=False, timeout_s=120):
    """The view saved to html (as View.save writes it), opened in the page and drawn: what its canvas
    shows, as an image (saved beside html as a PNG). end=True: at the end of its animation, which plays
    once from its start when the view comes into sight; it is taken to 0.1 s before its end and plays
    that last bit to its end by itself (three.js's own end of a clip, clamped at its last keys), so the
    picture is what a reader sees once it has played."""
    import time

    from test_site import canvas_image, viewer_state, wait_drawn

    page.open(view.save(html).resolve().as_uri(), settle_s=0.0)
    if end:
        ended = lambda s: bool(s) and not s["playing"] and s["duration"] > 0 and s["shown_at"] == pytest.approx(s["duration"])
        state, deadline = viewer_state(page, 0, to_end=0.1), time.monotonic() + timeout_s
        while not ended(state) and time.monotonic() < deadline:
            time.sleep(0.05)
            state = viewer_state(page, 0, to_end=0.1)
        assert ended(state), f"{html.name}: the animation did not play to its end: {state}"
    state = wait_drawn(page, 0, timeout_s, pause=not end)
    img, wrong = canvas_image(page, 0)
    assert img is not None and not wrong and state["frames"] >= 2, f"{html.name}: {wrong}, {state}"
    img.save(html.with_suffix(".png"))
    return img


@pytest.mark.browser
def test_cell_view_is_red_where_a_pose_collides_and_not_when_clear(c, shown, tmp_path):
    shots = {}
    for tag, q in (("clear", CLEAR), ("colliding", COLLIDING)):
        # (no TCP triad: its x axis is red too)
        v = viz.View(height=500).robot(q, torch=True).cell(c).contacts(c.touching(q))
        shots[tag] = drawn(shown, v, tmp_path / f"{tag}.html")
    assert red_pixels(shots["clear"]) == 0
    assert red_pixels(shots["colliding"]) > 5000           # the whole table top turns red
    # the same pose with the contact colour left off has no red: the red comes from contacts()
    v = viz.View(height=500).robot(COLLIDING, torch=True).cell(c)
    assert red_pixels(drawn(shown, v, tmp_path / "plain.html")) == 0


@pytest.mark.browser
def test_an_animation_into_the_table_ends_red(c, shown, tmp_path):
    t = np.linspace(0.0, 1.0, 26)
    q = CLEAR + np.outer(t, COLLIDING - CLEAR)
    hits = c.collisions(q, t)
    v = viz.View(height=500).robot(CLEAR, torch=True).cell(c).animate(t, q)
    plain = drawn(shown, v, tmp_path / "plain.html", end=True)
    v.contacts(hits)
    red = drawn(shown, v, tmp_path / "red.html", end=True)
    assert red_pixels(plain) == 0                          # played to its end without the hits: no red
    assert red_pixels(red) > 5000                          # with them: the table red where the motion ends


@pytest.mark.browser
def test_an_animation_whose_contacts_end_before_it_ends_shows_no_red_at_its_end(c, shown, tmp_path):
    t, q, hits = overlapping_hits(c)
    v = viz.View(height=500).robot(CLEAR, torch=True).cell(c).animate(t, q).contacts(hits)
    end = drawn(shown, v, tmp_path / "end.html", end=True)
    assert red_pixels(end) == 0, f"red left on at the end of the animation: {tmp_path / 'end.png'}"
