"""The text of the chapters: goals, check-yourself questions with folded answers, and references
that a student can follow inside the repository."""
import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
# every chapter has the common form: goals at the top, questions with folded answers
STRUCTURED = [p.name[:2] for p in NOTEBOOKS]

LINK = re.compile(r"\]\(([^)\s]+)\)")
FOLD = re.compile(r"<details>\s*<summary>Answers?</summary>(.*?)</details>", re.S)


def markdown(path):
    nb = json.loads(path.read_text(encoding="utf-8"))
    return ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown"]


def chapter(number):
    return next(p for p in NOTEBOOKS if p.name.startswith(number + "_"))


@pytest.mark.parametrize("number", STRUCTURED)
def test_a_chapter_opens_with_its_number_and_its_goals(number):
    first = markdown(chapter(number))[0]
    assert first.startswith(f"# {number} · "), first.splitlines()[0]
    assert "**You will be able to**" in first and re.search(r"^\* ", first, re.M), first


@pytest.mark.parametrize("number", STRUCTURED)
def test_every_check_yourself_has_its_answers_folded_away(number):
    cells = markdown(chapter(number))
    text = "\n".join(cells)
    questions = [i for i, c in enumerate(cells) if re.search(r"check yourself", c, re.I)]
    assert questions, "no check-yourself questions"
    for i in questions:
        # the answers follow in the same cell or the next one, inside <details>, never in plain view
        after = "\n".join(cells[i:i + 2])
        fold = FOLD.search(after)
        assert fold, f"the questions of cell {i} have no <details><summary>Answer</summary> after them"
        asked = re.findall(r"^(\d+)\. ", after[:fold.start()].split("heck yourself", 1)[1], re.M)
        answered = re.findall(r"^(\d+)\. ", fold.group(1), re.M)
        assert asked and asked == answered, f"questions {asked}, answers {answered}"
    assert text.count("<details>") == text.count("</details>")


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_every_link_of_a_chapter_points_at_a_file_of_the_repository(path):
    for cell in markdown(path):
        for target in LINK.findall(cell):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue
            file = (path.parent / target.split("#")[0]).resolve()
            assert file.is_file() and ROOT in file.parents, f"{path.name} links to {target}, not a file here"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_no_chapter_points_at_notes_outside_the_repository(path):
    text = "\n".join(markdown(path)).lower()
    for phrase in ("reference notes", "../shared", "reference/kr5-arc"):
        assert phrase not in text, f"{path.name} mentions {phrase!r}; the facts are in docs/kr5-arc.md"


def test_the_facts_page_holds_what_the_chapters_cite():
    page = (ROOT / "docs" / "kr5-arc.md").read_text(encoding="utf-8")
    for fact in ("-155 .. +155", "1128", "915 | 0 | 1120", "800 | 0 | 1005", "1.920417", "atan(120/620) = 10.954",
                 "S 'B010',T 'B000010'", "Rz(A) · Ry(B) · Rx(C)", "C_PTP C_DIS", "alpha5 = -90"):
        assert fact in page, fact


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name[:2])
def test_a_chapter_that_plots_asks_for_inline_figures_before_its_first_plot(path):
    """Every chapter that draws with matplotlib says `%matplotlib inline` in its first code cell
    that imports it, so that all chapters show their figures the same way."""
    nb = json.loads(path.read_text(encoding="utf-8"))
    code = ["".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code"]
    first = next((c for c in code if re.search(r"^\s*import matplotlib|^\s*from matplotlib", c, re.M)), None)
    if first is None:
        assert not any("plt." in c for c in code), "plots without importing matplotlib"
        return
    assert "%matplotlib inline" in first, first.splitlines()[:3]


def test_the_workflow_figure_of_chapter_00_shows_every_step_of_its_table():
    nb = json.loads(chapter("00").read_text(encoding="utf-8"))
    cells = ["".join(c["source"]) for c in nb["cells"]]
    table = next(c for c in cells if c.startswith("## The workflow"))
    steps = re.findall(r"^\| \*\*(.+?)\*\* \|", table, re.M)
    figure = next(c for c in cells if c.startswith("steps = ["))
    drawn = [s.replace("\\n", " ") for s in re.findall(r'"([^"]+)"', figure.split("]")[0])]
    assert len(steps) == 6 and len(drawn) == len(steps), (steps, drawn)
    for step, box in zip(steps, drawn):
        assert box.lower().startswith(step.lower()), (step, box)


# --- the numbers and the geometry a chapter states, computed -------------------------------------------

def test_chapter_04_theta3_step_the_forearm_is_dh_z3_and_x3_points_at_theta2_minus_theta3():
    """Chapter 04: DH x3 points at theta2 - theta3 in the arm's plane (across the forearm: up at HOME, where
    theta2 - theta3 = 90 deg and the forearm is level); the forearm (z3) at theta2 - theta3 - 90 deg; the line
    from the elbow to the wrist centre delta further round: q1 + q2 = theta2 - theta3 - 90 deg + delta."""
    import numpy as np

    from kr5lib import dh, ik, kuka

    text = "\n".join(markdown(chapter("04")))
    assert "q_1 + q_2 = \\theta_2 - \\theta_3 - 90° + \\delta" in text and "at HOME\n$\\theta_2 - \\theta_3 = 90°$" in text
    delta = np.degrees(np.arctan2(0.120, 0.620))
    rng = np.random.default_rng(4)
    for axes in [kuka.HOME] + [np.r_[0.0, rng.uniform(-150, -10), rng.uniform(-10, 150), 0, 0, 0] for _ in range(5)]:
        th = kuka.axes_to_dh(np.asarray(axes, float))
        frames = [np.eye(4)]
        for k in range(3):
            frames.append(frames[-1] @ dh.dh_transform(th[k], dh.KR5_ARC.b[k], dh.KR5_ARC.a[k], dh.KR5_ARC.alpha[k]))
        angle = lambda v: np.degrees(np.arctan2(v[2], v[0]))          # in the arm's plane (A1 = 0: x-z)
        phi = np.degrees(th[1] - th[2])
        pw = ik.wrist_centre(dh.KR5_ARC.forward(th))
        wrap = lambda a: (a + 180.0) % 360.0 - 180.0
        assert abs(wrap(angle(frames[3][:3, 0]) - phi)) < 1e-9                 # x3 at theta2 - theta3
        assert abs(wrap(angle(frames[3][:3, 2]) - (phi - 90.0))) < 1e-9        # the forearm, z3
        assert abs(wrap(angle(pw - frames[2][:3, 3]) - (phi - 90.0 + delta))) < 1e-9   # elbow -> wrist centre
    th = kuka.axes_to_dh(kuka.HOME)
    assert abs(np.degrees(th[1] - th[2]) - 90.0) < 1e-9


def test_chapter_07_refused_touches_turn_about_the_a4_axis_30_deg_off_the_flange_x():
    import numpy as np

    from kr5lib import calibration, kuka

    R = kuka.abc_to_matrix(np.array([kuka.forward([0, -90, 90, a4, 30, 0])[3:] for a4 in (0, 30, 60, 90)]))
    turn = R[0].T @ R[1]                                        # the turn from touch 1 to touch 2, in the flange
    w, v = np.linalg.eig(turn)
    axis = np.real(v[:, np.argmin(np.abs(w - 1))])
    assert abs(np.degrees(np.arccos(abs(axis[0]))) - 30.0) < 1e-6             # 30 deg off the flange's x
    try:
        calibration.tcp_4point([kuka.forward([0, -90, 90, a4, 30, 0]) for a4 in (0, 30, 60, 90)])
        raise AssertionError("the four A4 touches were not refused")
    except calibration.CalibrationError as exc:
        assert "(0.87, -0.00, 0.50) in the flange frame" in str(exc)
    text = "\n".join(markdown(chapter("07")))
    assert "differ only in A4 (A5 = 30°, so every one turns about the A4 axis, 30° off\n   the flange's x)" in text


def test_chapter_07_reach_of_the_fillet_orientation_is_as_the_text_counts_it():
    import numpy as np

    from kr5lib import cell, kuka

    c = cell.load()
    abc = cell.torch_pose(c.frame_pose("seam_start"), 45.0, 0.0)[3:].round(6) + 0.0
    r = cell.reach(abc_deg=abc, height_mm=10.0, cell=c)
    reached = r.count > 0
    assert (int(reached.sum()), r.count.size, round(100 * reached.mean())) == (226, 315, 72)
    statuses = {tuple(sorted({s for s, _ in v})) for row in r.status_turns for v in row if v}
    assert statuses == {(2, 6)}
    four_each = sum(1 for row in r.status_turns for v in row
                    if v and all(sum(1 for s, _ in v if s == S) == 4 for S in (2, 6)))
    assert four_each == 181
    lost = [(x, y) for iy, y in enumerate(r.y_mm) for ix, x in enumerate(r.x_mm) if not reached[iy, ix]]
    near = [(x, y) for x, y in lost if x < 975]
    on_part = [(x, y) for x, y in lost if x >= 975]
    assert (len(near), len(on_part)) == (40, 49)
    assert round(min(x for x, _ in near)) == 800 and round(max(x for x, _ in near)) == 950
    assert round(min(x for x, _ in on_part)) == 1000 and round(max(x for x, _ in on_part)) == 1350
    # next to the robot no solution is within the axis ranges; on the part there are, and the cell refuses them
    z = r.z_mm
    assert all(len(kuka.inverse([x, y, z, *abc], tool=cell.TORCH_TOOL)) == 0 for x, y in near)
    assert all(len(kuka.inverse([x, y, z, *abc], tool=cell.TORCH_TOOL)) > 0 for x, y in on_part)
    text = "\n".join(markdown(chapter("07")))
    for claim in ("226 of the 315 table points (72 %)", "Most of them (181)", "Of the 89 points lost, 40",
                  "(x 800 to\n950 mm)", "49 on the part and\nits fixture (x 1000 to 1350 mm)"):
        assert claim in text, claim


# --- every figure readable at the notebook's width ------------------------------------------------------
# JupyterLab shows a figure at its size in pixels, or shrunk to the width of the notebook when it is wider.
# At 900 px (a notebook beside the file browser on a laptop's screen) every text of a matplotlib figure must
# stand at least 9 px high. Each chapter's one run under nbval (tests/conftest.py) measures each figure as
# the inline backend writes it: its PNG width and the font size of every text drawn.

NOTEBOOK_WIDTH_PX = 900
MIN_TEXT_PX = 9.0
FIGURE_CHAPTERS = ("00", "01", "02", "03", "04", "05", "06", "07", "08", "09", "10", "11")


def figure_text_px(result):
    """(code cell number, PNG width px, smallest text px on screen, the smallest texts) of every figure
    that the chapter's run under nbval drew (chapter_run's result, measured by tests/nbenv.py)."""
    from conftest import executed_notebook
    from nbenv import figures_drawn

    out = []
    for number, width, dpi, size_pt, texts in figures_drawn(result["figures"], executed_notebook(result)):
        if size_pt is not None:
            px = size_pt * dpi / 72.0 * min(1.0, NOTEBOOK_WIDTH_PX / width)
            out.append((number, width, round(px, 1), [tuple(t) for t in texts]))
    return out


@pytest.mark.notebooks
@pytest.mark.parametrize("number", FIGURE_CHAPTERS)
def test_every_figure_of_a_chapter_reads_at_the_notebooks_width(number, chapter_run):
    figures = figure_text_px(chapter_run(chapter(number).stem))
    assert figures, f"chapter {number} drew no figure"
    small = [f for f in figures if f[2] < MIN_TEXT_PX]
    assert small == [], (f"chapter {number}: figures whose smallest text is under {MIN_TEXT_PX} px at "
                         f"{NOTEBOOK_WIDTH_PX} px (cell, PNG width, px, smallest texts): {small}")
