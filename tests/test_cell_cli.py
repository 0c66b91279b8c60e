"""The collision check of `python -m kr5lib.krl generate/replay` (kr5lib.cell.check_program).

Each colliding program of tests/data/cell/ is refused with its FILE:LINE and the two bodies, and
nothing is written; the same program in a cell whose obstacle is moved away is accepted; the
floor is checked without a cell; the replay of the same program refuses it with the same hit.
"""
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from kr5lib import cell, kuka
from kr5lib.krl.__main__ import main
from kr5lib.krl.emit import write_program
from kr5lib.krl.inputfmt import read_input

DATA = Path(__file__).parent / "data"
CELL = str(cell.WELDING_CELL_URDF)
SEED = str(DATA / "seed_Input.txt")

# input, the line of the colliding motion, the two bodies of the first hit, the body to move away
# (ptp_table selects no tool: the bare flange is said with --tool flange, see TOOL_OF)
CASES = {
    "ptp_table": ("ptp_table.txt", 5, {"mounting_flange", "table"}, "table"),
    "lin_fixture": ("lin_fixture.txt", 7, {"nozzle", "fixture"}, "fixture"),
    "circ_workpiece": ("circ_workpiece.txt", 6, {"nozzle", "workpiece"}, "workpiece"),
}
HIT = re.compile(r"(?P<where>.+):(?P<line>\d+): at t = (?P<t>\d+\.\d{3}) s (?P<a>\w+) and (?P<b>\w+) "
                 r"(?:overlap by|are) (?P<d>\d+\.\d) mm(?: apart)? \(clearance (?P<c>-?[\d.]+) mm; ")
TOOL_OF = {"ptp_table.txt": ["--tool", "flange"]}


def _run(capsys, *argv):
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def _hit(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    m = HIT.match(lines[0])
    assert m, err
    return m


def _motions(path):
    """The motion program (kr5lib.motion) of an input file, as generate checks it."""
    p = read_input(path)
    return p._motions(p.resolve())


def _moved_cell(tmp_path, body, offset_m):
    """The welding cell's URDF with one body's fixed joint moved by offset_m (x, y, z m)."""
    text = cell.cell_urdf_text()
    joint = (f'<joint name="{body}_joint" type="fixed">\n    <parent link="floor"/>\n    '
             f'<child link="{body}"/>\n    <origin xyz="0 0 0" rpy="0 0 0"/>')
    assert text.count(joint) == 1
    text = text.replace(joint, joint.replace('xyz="0 0 0"', 'xyz="{} {} {}"'.format(*offset_m)))
    path = tmp_path / f"cell_without_{body}.urdf"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("case", sorted(CASES))
def test_colliding_motion_refused_with_its_line_and_bodies(case, tmp_path, capsys):
    name, line, bodies, _ = CASES[case]
    path = DATA / "cell" / name
    out = tmp_path / "out"
    rc, stdout, err = _run(capsys, "generate", path, "-o", out, "--cell", CELL, *TOOL_OF.get(name, []))
    assert rc == 1 and stdout == ""
    m = _hit(err)
    assert m["where"] == str(path) and int(m["line"]) == line
    assert {m["a"], m["b"]} == bodies
    # the hit's time lies in the motion of that line, as the controller model plans it
    s = read_input(path).plan()
    k = int(round(float(m["t"]) / 0.012))
    assert s.t[k] == pytest.approx(float(m["t"])) and int(s.line[k]) == line
    # the distance printed is the one the cell measures at that sample
    c = cell.load(CELL, cell.program_tool(_motions(path), (TOOL_OF.get(name) or [None, None])[1], CELL))
    pair = c.pair_names.index((m["a"], m["b"]))
    assert -c.distances(s.axes[k:k + 1])[0, pair] == pytest.approx(float(m["d"]), abs=0.06)
    assert not out.exists()


def test_refusal_leaves_earlier_files_as_they_were(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "KUKASRC.src").write_text("old src")
    (out / "KUKASRC.dat").write_text("old dat")
    rc, _, _ = _run(capsys, "generate", DATA / "cell" / "lin_fixture.txt", "-o", out, "--cell", CELL)
    assert rc == 1
    assert sorted(p.name for p in out.iterdir()) == ["KUKASRC.dat", "KUKASRC.src"]
    assert (out / "KUKASRC.src").read_text() == "old src" and (out / "KUKASRC.dat").read_text() == "old dat"


@pytest.mark.parametrize("case", sorted(CASES))
def test_same_program_with_the_obstacle_moved_away_is_accepted(case, tmp_path, capsys):
    name, _, _, body = CASES[case]
    moved = _moved_cell(tmp_path, body, (0.0, 1.5, 0.0))
    # the moved URDF really moves the body, and nothing else
    lo0, hi0 = cell._body_box(cell.load(CELL, None), body)
    lo1, hi1 = cell._body_box(cell.load(moved, None), body)
    assert (lo1 - lo0).round(6).tolist() == [0.0, 1500.0, 0.0] and (hi1 - hi0).round(6).tolist() == [0.0, 1500.0, 0.0]
    out = tmp_path / "out"
    tool = TOOL_OF.get(name, [])
    rc, stdout, err = _run(capsys, "generate", DATA / "cell" / name, "-o", out, "--cell", moved, *tool)
    assert rc == 0, err
    assert (out / "KUKASRC.src").is_file() and (out / "KUKASRC.dat").is_file()
    rc, _, err = _run(capsys, "replay", out / "KUKASRC.src", "-o", tmp_path / "log.csv", "--cell", moved, *tool)
    assert rc == 0, err
    assert (tmp_path / "log.csv").is_file()


@pytest.mark.parametrize("with_cell", [False, True])
def test_flange_through_the_floor_refused_with_or_without_a_cell(with_cell, tmp_path, capsys):
    path = DATA / "cell" / "ptp_floor.txt"
    out = tmp_path / "out"
    rc, _, err = _run(capsys, "generate", path, "-o", out, *(["--cell", CELL, "--tool", "flange"] if with_cell else []))
    assert rc == 1
    m = _hit(err)
    assert int(m["line"]) == 5 and {m["a"], m["b"]} == {"mounting_flange", "floor"}
    assert not out.exists()
    if with_cell:       # no tool data in a cell: the torch is mounted, and its nozzle goes in first
        rc, _, err = _run(capsys, "generate", path, "-o", out, "--cell", CELL)
        m = _hit(err)
        assert rc == 1 and int(m["line"]) == 5 and {m["a"], m["b"]} == {"nozzle", "floor"}


def test_folded_arm_refused_without_a_cell(tmp_path, capsys):
    # the arm folded onto the column: self-collision is checked with no cell too
    path = tmp_path / "fold.txt"
    path.write_text("HOME AXIS 0 -90 90 0 0 0\nTRAP AXIS 0 -90 90 0 0 0 50\nTRAP AXIS 0 -180 -15 0 0 0 30\n")
    rc, _, err = _run(capsys, "generate", path, "-o", tmp_path / "out")
    assert rc == 1
    m = _hit(err)
    assert int(m["line"]) == 3 and {m["a"], m["b"]} == {"arm", "column"}


@pytest.mark.parametrize("case", sorted(CASES) + ["floor"])
def test_replay_reports_the_same_hit(case, tmp_path, capsys):
    name, _, _, _ = CASES.get(case, ("ptp_floor.txt", None, None, None))
    path = DATA / "cell" / name
    tool = TOOL_OF.get(name, [])
    rc, _, gen_err = _run(capsys, "generate", path, "-o", tmp_path / "refused", "--cell", CELL, *tool)
    assert rc == 1
    # the KRL of the same program, written without the check
    src, _ = write_program(read_input(path), tmp_path / "krl")
    log = tmp_path / "log.csv"
    rc, stdout, err = _run(capsys, "replay", src, "-o", log, "--cell", CELL, *tool)
    assert rc == 1 and stdout == ""
    g, r = _hit(gen_err), _hit(err)
    assert r["where"] == "KUKASRC.src"
    # the same hit: time, bodies, distance and clearance; the line is that of the .src's motion
    assert gen_err.split(": ", 1)[1] == err.split(": ", 1)[1]
    src_line = Path(src).read_text().splitlines()[int(r["line"]) - 1]
    kind = Path(path).read_text().splitlines()[int(g["line"]) - 1].split()[0]
    assert re.match(rf"\s*{ {'TRAP': 'PTP'}.get(kind, kind)}\b", src_line), src_line
    assert not log.exists()


@pytest.mark.parametrize("with_cell", [False, True])
def test_seed_program_accepted(with_cell, tmp_path, capsys):
    more = ["--cell", CELL] if with_cell else []
    rc, _, err = _run(capsys, "generate", SEED, "-o", tmp_path / "out", *more)
    assert rc == 0, err
    rc, _, err = _run(capsys, "replay", tmp_path / "out" / "KUKASRC.src", "-o", tmp_path / "log.csv", *more)
    assert rc == 0, err
    assert (tmp_path / "log.csv").read_text().count("\n") > 100


def test_tool_rule(tmp_path, capsys):
    path = DATA / "cell" / "lin_fixture.txt"
    motions = _motions(path)
    assert cell.program_tool(motions) == cell.TORCH_URDF              # it selects TORCH_TOOL
    assert cell.program_tool(motions, "flange") is None
    assert cell.program_tool(motions, "torch") == cell.TORCH_URDF
    flange_coords = _motions(DATA / "cell" / "ptp_table.txt")          # no tool data
    assert cell.program_tool(flange_coords) is None                    # the robot alone, without a cell
    assert cell.program_tool(flange_coords, None, CELL) == cell.TORCH_URDF   # the torch in the cell
    assert cell.program_tool(flange_coords, "flange", CELL) is None
    # a calibrated torch within the tolerance is the torch; beyond it, the tool must be said
    for frame, known in (("351.9 0 -150 0 45 0", True), ("350 0 -150 0.9 45 0", True),
                         ("352.1 0 -150 0 45 0", False), ("350 0 -150 0 46.1 0", False),
                         ("0 0 200 0 0 0", False), ("1.9 0 0 0 0 0", True)):
        f = tmp_path / "near.txt"
        f.write_text(path.read_text().replace("TOOL FRAME 350 0 -150 0 45 0", f"TOOL FRAME {frame}"))
        m = _motions(f)
        if known:
            assert cell.program_tool(m, None, CELL) == cell.TORCH_URDF, frame
            continue
        with pytest.raises(cell.ToolError, match=r"is no known tool .*say which tool is mounted, --tool") as e:
            cell.program_tool(m, None, CELL)
        assert str(e.value).startswith(f"{f}:6: "), frame           # the first motion with that $TOOL
        assert cell.program_tool(m) is None                            # without a cell: the robot alone
        o = tmp_path / frame.replace(" ", "_")
        rc, out, err = _run(capsys, "generate", f, "-o", o, "--cell", CELL)
        assert rc == 1 and out == "" and err.startswith(f"{f}:6: the program's $TOOL {{X ") and \
            err.count("\n") == 1, err
        assert not o.exists()
        rc, _, err = _run(capsys, "generate", f, "-o", o, "--cell", CELL, "--tool", "flange")
        assert rc == 0, err                                            # said: accepted
    # the bare flange passes over the clamp that the torch's nozzle runs through ...
    rc, _, err = _run(capsys, "generate", path, "-o", tmp_path / "a", "--cell", CELL, "--tool", "flange")
    assert rc == 0, err
    # ... and --tool torch mounts the torch on a program whose TCP is another tool's
    f.write_text(path.read_text().replace("TOOL FRAME 350 0 -150 0 45 0", "TOOL FRAME 0 0 200 0 0 0"))
    rc, _, err = _run(capsys, "generate", f, "-o", tmp_path / "b", "--cell", CELL, "--tool", "torch")
    assert rc == 1 and _hit(err)["a"] in ("torch", "nozzle", "wire", "wire_tip"), err


# --- the escapes of a check at the samples alone, with a tool guessed from the TCP ----------

def program_text(tool, moves, home=(0, -90, 90, 0, 0, 0)):
    """An input file: HOME, TOOL FRAME (None: no tool data), each (kind, TCP pose, speed) with
    the S and T of the solution nearest the point before; no GO HOME."""
    lines = ["HOME AXIS " + " ".join(f"{v:g}" for v in home)]
    if tool is not None:
        lines.append("TOOL FRAME " + " ".join(f"{v:g}" for v in tool))
    q = np.asarray(home, float)
    for kind, pose, speed in moves:
        q = kuka.closest(kuka.inverse(pose, tool=tool), q)
        S, T = kuka.status_turn(q)
        lines.append(f"{kind} POS " + " ".join(f"{v:.3f}" for v in pose) + f" {int(S)} {int(T)} {speed}")
    return "\n".join(lines) + "\n"


CALIBRATED = (350.5, 0.0, -150.0, 0.0, 45.0, 0.0)     # the torch's TCP 0.5 mm off, as calibrated
ESCAPES = {
    # the wire down onto the table beside the workpiece, 70 mm into it with a calibrated torch
    "calibrated_tcp": (CALIBRATED, [("TRAP", [1100, -350, 520, 0, 90, 0], 30), ("LIN", [1100, -350, 330, 0, 90, 0], 0.1)],
                       4, {"wire_tip", "table"}),
    # flange coordinates (no TOOL FRAME): the flange 200 mm above the table, the torch under it in the table
    "flange_coordinates": (None, [("TRAP", [1100, -350, 600, 0, 90, 0], 30)], 2, {"wire_tip", "table"}),
    # the wire 14 mm into the base plate, the nozzle 1 mm above it
    "wire_stickout": (cell.TORCH_TOOL, [("TRAP", [1100, -100, 520, 0, 90, 0], 30),
                                        ("LIN", [1100, -100, 396, 0, 90, 0], 0.05)], 4, {"wire_tip", "workpiece"}),
    # the nozzle's side laid on the top of the web, at 0 mm, and lifted off again
    "nozzle_at_0_mm": (cell.TORCH_TOOL, [("TRAP", [1150, -30, 600, -90, 0, 180], 30),
                                         ("LIN", [1150, -30, 521, -90, 0, 180], 0.05),
                                         ("LIN", [1150, -30, 600, -90, 0, 180], 0.05)], 4, {"nozzle", "workpiece"}),
}


def refused_by_generate_and_replay(capsys, tmp_path, path, *more):
    """(generate's hit, replay's hit) of a program refused by both with --cell; the same hit."""
    rc, out, gen_err = _run(capsys, "generate", path, "-o", tmp_path / "refused", "--cell", CELL, *more)
    assert rc == 1 and out == "", gen_err
    assert not (tmp_path / "refused").exists()
    src, _ = write_program(read_input(path), tmp_path / "krl")          # the KRL, written without the check
    rc, out, rep_err = _run(capsys, "replay", src, "-o", tmp_path / "log.csv", "--cell", CELL, *more)
    assert rc == 1 and out == "" and not (tmp_path / "log.csv").exists()
    assert gen_err.split(": ", 1)[1] == rep_err.split(": ", 1)[1]       # time, bodies, distance alike
    return _hit(gen_err), _hit(rep_err)


@pytest.mark.parametrize("case", sorted(ESCAPES))
def test_each_escape_is_refused_by_generate_and_replay_with_the_bodies_and_the_time(case, tmp_path, capsys):
    tool, moves, line, bodies = ESCAPES[case]
    path = tmp_path / f"{case}.txt"
    path.write_text(program_text(tool, moves))
    g, r = refused_by_generate_and_replay(capsys, tmp_path, path)
    assert g["where"] == str(path) and int(g["line"]) == line and {g["a"], g["b"]} == bodies
    assert r["where"] == "KUKASRC.src" and g["t"] == r["t"]
    # the hit's time lies in the motion of its line, as the controller plans it
    s = read_input(path).plan()
    k = int(round(float(g["t"]) / 0.012))
    assert int(s.line[k]) == line
    # each was let through by the check before: the bare flange guessed from the TCP, the
    # samples alone, no wire, a contact at 0 mm allowed
    motions = _motions(path)
    if case in ("calibrated_tcp", "flange_coordinates"):
        assert cell.load(CELL, None).collisions(s.axes, s.t) == []                   # the bare flange is clear
        rc, _, err = _run(capsys, "generate", path, "-o", tmp_path / "said", "--cell", CELL, "--tool", "flange")
        assert rc == 0, err                                                          # and said so, accepted
        torch = cell.load(CELL, cell.TORCH_URDF)
        nozzle = torch.pair_names.index(("nozzle", "table"))
        depth = -torch.distances(s.axes)[:, nozzle].min()
        assert depth > 50.0                                                          # the nozzle deep in the table
    if case == "wire_stickout":
        tcp_z = s.pose[:, 2].min()
        assert tcp_z == pytest.approx(396.0, abs=1e-3)                               # 14 mm into the 410 mm plate top
        c = cell.load(CELL, cell.TORCH_URDF)
        nozzle = c.pair_names.index(("nozzle", "workpiece"))
        assert c.distances(s.axes)[:, nozzle].min() == pytest.approx(1.0, abs=0.01)  # the nozzle keeps 1 mm
    if case == "nozzle_at_0_mm":
        c = cell.load(CELL, cell.program_tool(motions))
        assert g["d"] == "0.0"
        nozzle = c.pair_names.index(("nozzle", "workpiece"))
        # the LIN stops exactly on the web, at an instant of its own (the plan's target), which the
        # 12 ms samples need not hit: a contact there (to the 3 decimals of the pose), no overlap anywhere
        (q_stop,) = [q for _, q, exact, ln, _ in s.targets if ln == line and exact]
        assert 0.0 <= c.distances(np.array([q_stop]))[0, nozzle] < 0.01
        assert c.distances(s.axes)[:, nozzle].min() >= 0.0
        others = np.delete(c.distances(s.axes) - c.clearances() * 1000.0, nozzle, axis=1)
        assert (others > 0).all()                                                    # nothing else is near


def test_bad_cell_file_is_one_line(tmp_path, capsys):
    missing = tmp_path / "nowhere.urdf"
    rc, _, err = _run(capsys, "generate", SEED, "-o", tmp_path / "out", "--cell", missing)
    assert rc == 1 and err.strip() == f"{missing}: no such URDF file (--cell)"
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'>")
    rc, _, err = _run(capsys, "generate", SEED, "-o", tmp_path / "out", "--cell", broken)
    assert rc == 1 and err.startswith(f"{broken}: ") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_cli_start_imports_no_collision_library(tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("TRAP AXIS 0 -90 90 0 0 0\n")
    code = ("import sys; from kr5lib.krl.__main__ import main; "
            f"rc = main(['generate', {str(bad)!r}, '-o', {str(tmp_path / 'out')!r}]); "
            "print(rc, 'coal' in sys.modules, 'pinocchio' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path,
                       env=None, check=True)
    assert r.stdout.split() == ["1", "False", "False"], r.stderr


# 18 PTPs at 100 % (PDAT ACC 100: $ACC_AXIS at the profile's DEF_ACC_PTP, 50 %) across the web of
# the workpiece (8 mm thick, x 1146 .. 1154, top at z 510), the wire pointing down and its tip 3 mm
# below the web's top where it crosses, more than 18 mm from one 12 ms sample to the next. The PTPs
# out and back take as long, and one crosses as long after its start as the other before its end:
# the WAITs (the first, then one after each PTP out and one after each PTP back) put every crossing
# half-way between two samples
NEAR, FAR = "5.9567 -93.4298 111.4009 -9.1495 27.4832 12.3512", "4.2453 -63.3252 75.5827 -5.5236 32.9429 7.6444"
ACROSS_THE_WEB = ("HOME AXIS 0 -90 90 0 0 0\nTOOL FRAME 350 0 -150 0 45 0\n"
                  f"TRAP AXIS {NEAR} 30\nWAIT SEC 0.0044\n"
                  + "".join(f"TRAP AXIS {FAR} 100\nWAIT SEC 0.007\nTRAP AXIS {NEAR} 100\nWAIT SEC 0.001\n"
                            for _ in range(9)))
ACROSS_LINES = list(range(5, 41, 2))          # the 18 PTPs' lines, a WAIT after each


def test_eighteen_fast_ptps_across_the_web_collide_between_the_samples(tmp_path, capsys, monkeypatch):
    path = tmp_path / "across.txt"
    path.write_text(ACROSS_THE_WEB)
    s = read_input(path).plan()
    c = cell.load(CELL, cell.TORCH_URDF)
    # at the 12 ms samples the wire is always beside the web: the samples alone let it through
    assert c.collisions(s.axes, s.t, s.line, swept=False) == []
    # every 0.5 ms, the same profile (the controller model planned at a finer cycle) puts the
    # wire's tip 3 mm into the web, 2 mm deeper than its tip may go, once in each PTP
    from kr5lib import motion
    monkeypatch.setattr(motion, "IPO_CYCLE_S", 0.0005)
    dense = read_input(path).plan()
    monkeypatch.undo()
    assert np.allclose(dense.axes[::24][:len(s.t)], s.axes[:len(dense.axes[::24])], atol=1e-9)
    truth = c.collisions(dense.axes, dense.t, dense.line, swept=False)
    assert len(truth) == 18 and {(h.body_a, h.body_b) for h in truth} == {("wire_tip", "workpiece")}
    assert all(-3.1 < h.distance_mm < -2.9 for h in truth) and sorted({h.line for h in truth}) == ACROSS_LINES
    assert all(abs(h.t_s % 0.012 - 0.006) < 0.001 for h in truth)      # half-way between two samples
    tcp = kuka.forward(s.axes, tool=cell.TORCH_TOOL)
    step = np.linalg.norm(np.diff(tcp[:, :3], axis=0), axis=1)
    assert step.max() > 18.0                        # mm per cycle: more than twice the web's 8 mm
    # the check between the samples finds each of them, at its time within a cycle
    swept = c.collisions(s.axes, s.t, s.line)
    assert [(h.body_a, h.body_b, h.line) for h in swept] == [(h.body_a, h.body_b, h.line) for h in truth]
    for a, b in zip(swept, truth):
        assert abs(a.t_s - b.t_s) < 0.012 and a.distance_mm < -2.5
    # and generate and replay refuse the program with the two bodies and that time
    g, r = refused_by_generate_and_replay(capsys, tmp_path, path)
    assert int(g["line"]) == 5 and {g["a"], g["b"]} == {"wire_tip", "workpiece"}
    assert abs(float(g["t"]) - truth[0].t_s) < 0.012 and g["t"] == r["t"]
