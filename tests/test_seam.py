"""A weld seam taught in the welding cell: the torch's orientation from a work and a travel angle
(cell.torch_pose), points as the controller records them (cell.teach), and the seam program of
chapter 07 replayed clear of the cell, the same seam taught 60 mm too low reported with its hits."""
import numpy as np
import pytest

from kr5lib import cell, kuka, trajectory
from kr5lib.krl import emit, inputfmt, replay


@pytest.fixture(scope="module")
def c():
    return cell.load()


def angles_of(seam_pose, tcp_pose):
    """(work, travel) deg read back from the wire (the TCP's x) in the seam's frame."""
    R = kuka.abc_to_matrix(seam_pose[3:])
    w = R.T @ kuka.abc_to_matrix(tcp_pose[3:])[:, 0]
    return np.degrees(np.arctan2(-w[2], -w[1])), np.degrees(np.arcsin(w[0]))


def test_the_work_and_travel_angles_come_back_from_the_wire():
    rng = np.random.default_rng(12)
    for _ in range(40):
        seam = np.r_[rng.uniform(-500, 500, 3), rng.uniform(-180, 180), rng.uniform(-80, 80), rng.uniform(-180, 180)]
        work, travel = rng.uniform(5, 90), rng.uniform(-45, 45)
        p = cell.torch_pose(seam, work, travel)
        assert np.allclose(p[:3], seam[:3])                       # the TCP stays on the seam point
        R = kuka.abc_to_matrix(p[3:])
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)
        got_work, got_travel = angles_of(seam, p)
        if work < 89.9:                          # at 90 deg the wire's y-z projection is the plate's normal
            assert got_work == pytest.approx(work, abs=1e-9)
        assert got_travel == pytest.approx(travel, abs=1e-9)
        # the torch's bend lies across the seam: the TCP's y has no part along the wire, and leans along the seam
        assert R[:, 1] @ kuka.abc_to_matrix(seam[3:])[:, 0] > 0


def test_a_push_points_the_wire_ahead_and_a_drag_back(c):
    seam = c.frame_pose("seam_start")                 # travel along +y of $ROBROOT
    push = kuka.abc_to_matrix(cell.torch_pose(seam, 45, 10)[3:])[:, 0]
    drag = kuka.abc_to_matrix(cell.torch_pose(seam, 45, -10)[3:])[:, 0]
    assert push[1] > 0.17 and drag[1] < -0.17          # sin 10 deg = 0.1736 along the travel
    assert push[0] > 0 and push[2] < 0                 # into the web (+x), down onto the plate


def test_the_square_fillet_is_the_torch_bend_at_home(c):
    # 45 deg, no travel angle: the TCP's orientation of the torch at HOME (docs/cell.md)
    p = cell.torch_pose(c.frame_pose("seam_start"), 45.0, 0.0)
    home = kuka.forward(kuka.HOME, tool=cell.TORCH_TOOL)
    assert np.allclose(kuka.abc_to_matrix(p[3:]), kuka.abc_to_matrix(home[3:]), atol=1e-12)


@pytest.mark.parametrize("args, words", [
    (((0, 0, 0, 0, 0, 0), 0.0, 0.0), "work_angle_deg"),
    (((0, 0, 0, 0, 0, 0), 95.0, 0.0), "work_angle_deg"),
    (((0, 0, 0, 0, 0, 0), 45.0, 70.0), "travel_angle_deg"),
    (((0, 0, np.nan, 0, 0, 0), 45.0, 0.0), "seam_pose_mm"),
    (((0, 0, 0, 0, 0), 45.0, 0.0), "seam_pose_mm"),
])
def test_bad_angles_and_poses_are_named(args, words):
    with pytest.raises(ValueError, match=words):
        cell.torch_pose(*args)


def test_teach_gives_the_pose_in_the_base_with_the_status_of_its_axes(c):
    wp = c.frame_pose("workpiece_corner") + [0, 0, 0, 30, 0, 0]     # a base turned by 30 deg
    world = cell.torch_pose(c.frame_pose("seam_end"), 45.0, 10.0)
    in_base, S, T, axes = cell.teach(world, kuka.HOME, tool=cell.TORCH_TOOL, base=wp)
    assert np.allclose(kuka.forward_matrix(axes, tool=cell.TORCH_TOOL), kuka.pose_to_matrix(world), atol=1e-8)
    assert np.allclose(kuka.forward_matrix(axes, tool=cell.TORCH_TOOL, base=wp), kuka.pose_to_matrix(in_base),
                       atol=1e-8)
    assert (S, T) == tuple(int(v) for v in kuka.status_turn(axes))
    assert not np.allclose(in_base[:3], world[:3])                   # written from the base, not $ROBROOT
    with pytest.raises(kuka.KinematicsError):
        cell.teach(world + [3000, 0, 0, 0, 0, 0], kuka.HOME)


WORK, TRAVEL = 45.0, 10.0


def seam_program(c, drop_mm):
    """The weld of chapter 07: the straight seam by LIN, a quarter of the pipe's seam by CIRC."""
    base = c.frame_pose("workpiece_corner")

    def at(frame):
        return cell.torch_pose(frame - [0, 0, drop_mm, 0, 0, 0], WORK, TRAVEL)

    def off(pose, mm):
        return pose - np.r_[mm * kuka.abc_to_matrix(pose[3:])[:, 0], 0, 0, 0]

    centre = c.frame_pose("pipe_seam_centre")

    def on_pipe(phi):
        f = np.radians(phi)
        return at(centre + [40 * np.cos(f), 40 * np.sin(f), 0, phi - 90.0, 0, 0])

    start, end = at(c.frame_pose("seam_start")), at(c.frame_pose("seam_end"))
    p0, pm, p1 = on_pipe(180.0), on_pipe(135.0), on_pipe(90.0)
    moves = [("TRAP", "50", off(start, 80)), ("LIN", "0.1", start), ("LIN", "0.02", end), ("LIN", "0.1", off(end, 80)),
             ("LIN", "0.1", off(p0, 80)), ("LIN", "0.1", p0), ("CIRC", "0.02", pm, p1), ("LIN", "0.1", off(p1, 80))]
    lines = ["HOME AXIS 0 -90 90 0 30 0", "TOOL FRAME " + " ".join(f"{v:g}" for v in cell.TORCH_TOOL),
             "BASE FRAME " + " ".join(f"{v:g}" for v in base)]
    near = np.array([0.0, -90, 90, 0, 30, 0])
    for kind, speed, *poses in moves:
        words = []
        for pose in poses:
            in_base, S, T, near = cell.teach(pose, near, tool=cell.TORCH_TOOL, base=base)
            words += [f"{v:.3f}" for v in in_base]
        lines.append(f"{kind} POS " + " ".join(words) + f" {S} {T} {speed}")
    lines.append("GO HOME 50")
    program = inputfmt.parse_input("\n".join(lines) + "\n", file="seam.txt", name="SEAM")
    src, dat = emit.emit(program)
    return src, replay.replay_text(src, dat, "SEAM.src", "SEAM.dat"), program


def test_the_seam_replays_on_the_seam_and_clear_of_the_cell(c):
    src, log, program = seam_program(c, 0.0)
    program.check_collisions(cell.WELDING_CELL_URDF)        # generate --cell accepts it
    assert c.collisions(log.axes, log.t, log.line) == []
    assert not [v for v in trajectory.check_limits(log.t, log.axes) if v.kind in ("range", "speed")]
    # the TCP in the log is in the workpiece's base: the straight seam runs at x 146, z 0 from y 30 to 210.
    # Its two ends are exact stops, reached at the instants the plan names (its targets), which the
    # 12 ms samples need not hit: the ends are read there, the samples between them lie on the seam
    on_seam = (np.abs(log.pose[:, 0] - 146.0) < 1e-6) & (np.abs(log.pose[:, 2]) < 1e-6)
    seam_line = np.bincount(log.line[on_seam]).argmax()     # the LIN that welds it
    k = next(k for k, target in enumerate(log.targets) if target[3] == seam_line)
    (t0, q0, exact0, *_), (t1, q1, exact1, *_) = log.targets[k - 1], log.targets[k]
    base = c.frame_pose("workpiece_corner")
    assert exact0 and exact1
    assert np.allclose(kuka.forward(q0, tool=cell.TORCH_TOOL, base=base)[:3], [146.0, 30.0, 0.0], atol=1e-6)
    assert np.allclose(kuka.forward(q1, tool=cell.TORCH_TOOL, base=base)[:3], [146.0, 210.0, 0.0], atol=1e-6)
    between = (log.t > t0 - 1e-9) & (log.t < t1 + 1e-9)
    assert np.array_equal(on_seam, between)                  # on the seam exactly while it is welded
    y = log.pose[between, 1]
    assert np.all(np.diff(y) > 0) and 30.0 - 1e-6 <= y[0] and y[-1] <= 210.0 + 1e-6
    # the first and last samples are within one 12 ms cycle at the weld's 0.02 m/s of its ends
    assert y[0] - 30.0 < 0.24 and 210.0 - y[-1] < 0.24
    # and the CIRC's samples lie on the pipe's seam, 40 mm about its centre (150, 320) in the base
    circ_line = next(n for n, text in enumerate(src.splitlines(), 1) if text.lstrip().startswith("CIRC "))
    arc = log.pose[log.line == circ_line]
    assert len(arc) > 100
    assert np.allclose(np.hypot(arc[:, 0] - 150.0, arc[:, 1] - 320.0), 40.0, atol=1e-3)
    assert np.allclose(arc[:, 2], 0.0, atol=1e-6)
    # with the torch turning with the tangent: the work and travel angles hold on every sample of the arc
    phi = np.degrees(np.arctan2(arc[:, 1] - 320.0, arc[:, 0] - 150.0))
    for p, f in zip(arc[::25], phi[::25]):
        work, travel = angles_of(np.r_[p[:3], f - 90.0, 0, 0], p)
        assert (work, travel) == (pytest.approx(WORK, abs=1e-3), pytest.approx(TRAVEL, abs=1e-3))


def test_the_same_seam_60_mm_too_low_is_reported_with_lines_and_bodies(c):
    src, log, program = seam_program(c, 60.0)
    with pytest.raises(cell.CollisionError, match=r"^seam\.txt:\d+: ") as refused:     # generate --cell refuses it
        program.check_collisions(cell.WELDING_CELL_URDF)
    assert refused.value.hits
    hits = c.collisions(log.axes, log.t, log.line)
    assert hits
    text = src.splitlines()
    on_weld = [h for h in hits if text[h.line - 1].lstrip().startswith(("LIN", "CIRC"))]
    assert on_weld, [str(h) for h in hits]
    pairs = {frozenset((h.body_a, h.body_b)) for h in hits}
    assert frozenset(("nozzle", "workpiece")) in pairs and frozenset(("nozzle", "table")) in pairs
    assert all(h.distance_mm < h.clearance_mm for h in hits)
    # 60 mm is deep: the nozzle sinks tens of mm into the table, not a graze within the clearance
    assert min(h.distance_mm for h in hits if {h.body_a, h.body_b} == {"nozzle", "table"}) < -30.0
