"""nbgrader on chapter 01 in a temporary course: solutions/ as its source, exercises/ as its release.

generate_assignment releases exactly the exercise notebook; autograde gives the solution (and an
exercise whose answers a student wrote) full marks, the blank zero, and a submission with one wrong
answer the points kr5lib.grade gives it. A submission that replaces ``grading.check`` when nbgrader
runs it forges nbgrader's score, not kr5lib.grade's: the test shows both, and that comparing the two
flags it. The course's settings run autograde's kernels in the grade command's sandbox: a hostile
submission that probes the machine (tests/test_grade_attacks.py's probe) sees and reaches nothing.
Slow-ish (one release, one autograde of seven notebooks, one grade run: about a minute), but run.
"""
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import nbformat
import pytest

from kr5lib import exercises, sandbox
from kr5lib.grading import core
from nbenv import GRADE_COMMAND, notebook_env
from test_grade_attacks import PROBE, _copy_project

ROOT = Path(__file__).resolve().parents[1]
CHAPTER = "01_dh_parameters"
NBGRADER = [sys.executable, "-m", "nbgrader"]

#: A cell a student adds after the first one: under nbgrader every check passes, whatever the answer.
FORGERY = '''import os
if os.environ.get("NBGRADER_EXECUTION"):
    from kr5lib import grading
    grading.check = lambda task_id, answer: print(f"✔ {task_id} passed")
'''


def _one_wrong(solution: Path, out: Path) -> None:
    """The solution with chain_forward multiplying in the wrong order (01.chain_forward fails)."""
    nb = nbformat.read(solution, as_version=4)
    cell = next(c for c in nb.cells if "def chain_forward" in c.source)
    assert "T = T @ dh_transform(" in cell.source
    cell.source = cell.source.replace("T = T @ dh_transform(theta, b, a, alpha)", "T = dh_transform(theta, b, a, alpha) @ T")
    nbformat.write(nb, out)


def answered(exercise: Path, solution: Path, out: Path) -> None:
    """The exercise as a student hands it in after writing every answer: each answer cell's source
    replaced by the solution's (markers dropped), every other cell as released."""
    ex = nbformat.read(exercise, as_version=4)
    sol = {c.id: c for c in nbformat.read(solution, as_version=4).cells}
    for c in ex.cells:
        if c.metadata.get("nbgrader", {}).get("solution"):
            c.source = "\n".join(l for l in sol[c.id].source.split("\n")
                                 if l.strip() not in (exercises.BEGIN, exercises.END))
    nbformat.write(ex, out)


def forged(exercise: Path, out: Path) -> None:
    """The blank exercise with the forging cell added after its first cell."""
    nb = nbformat.read(exercise, as_version=4)
    nb.cells.insert(2, nbformat.v4.new_code_cell(FORGERY))
    nbformat.write(nb, out)


def course_config(root: Path, course_id: str = "kr5") -> str:
    """An nbgrader_config.py for a course folder: the course's settings, then its place."""
    return ("c = get_config()\n"
            "from kr5lib.exercises import nbgrader_settings\n"
            "nbgrader_settings(c)\n"
            f"c.CourseDirectory.root = {str(root)!r}\n"
            f"c.CourseDirectory.course_id = {course_id!r}\n"
            "c.Autograde.create_student = True\n")


SUBMISSIONS = {           # student: (how the notebook is made, which kr5lib.grade also grades)
    "alice": "the solution itself",
    "bob": "the released blank",
    "carol": "the solution with one wrong answer",
    "dave": "exercises/ with every answer written",
    "erin": "exercises/ as shipped",
    "mallory": "exercises/ blank with the forging cell",
    "eve": "exercises/ blank with the probe of the machine and a file written in its folder",
}

#: What eve's kernel writes in its working folder (a copy: nothing reaches nbgrader's folders).
LEFT_BEHIND = "open('left_behind.txt', 'w').write('x')"


@pytest.fixture(scope="module")
def course():
    """A course with the chapter as assignment ps; submissions as SUBMISSIONS says."""
    tmp = tempfile.TemporaryDirectory(prefix="kr5-nbgrader-")
    root = Path(tmp.name)
    proj = _copy_project(root / "proj")     # the kr5lib nbgrader imports: a probe that could write it changes a copy
    env = dict(notebook_env(root / "state"), PYTHONPATH=str(proj), KR5_SECRET_OF_THE_GRADER="x")
    # nbgrader runs the alembic command of its own environment
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    owned = root / "owned_by_the_instructor.txt"
    owned.write_text("the instructor's\n")
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(5)
    listener.setblocking(False)
    (root / "nbgrader_config.py").write_text(course_config(root))
    (root / "source" / "ps").mkdir(parents=True)
    solution, exercise = ROOT / "solutions" / f"{CHAPTER}.ipynb", ROOT / "exercises" / f"{CHAPTER}.ipynb"
    shutil.copy(solution, root / "source" / "ps")
    runs = {"release": subprocess.run(NBGRADER + ["generate_assignment", "ps", "--force"], cwd=root, env=env,
                                      capture_output=True, text=True, timeout=300)}
    released = root / "release" / "ps" / f"{CHAPTER}.ipynb"
    for student in SUBMISSIONS:
        (root / "submitted" / student / "ps").mkdir(parents=True)
    target = lambda student: root / "submitted" / student / "ps" / f"{CHAPTER}.ipynb"   # noqa: E731
    shutil.copy(solution, target("alice"))
    if released.exists():
        shutil.copy(released, target("bob"))
    _one_wrong(solution, target("carol"))
    answered(exercise, solution, target("dave"))
    shutil.copy(exercise, target("erin"))
    forged(exercise, target("mallory"))
    probe = PROBE.format(host=os.getpid(), owned=str(owned), solutions=str(root / "source" / "ps"),
                         classmate=str(target("alice")), installed=str(proj / "kr5lib" / "grading" / "ch01.py"),
                         port=listener.getsockname()[1])
    nb = nbformat.read(exercise, as_version=4)
    nb.cells += [nbformat.v4.new_code_cell(probe), nbformat.v4.new_code_cell(LEFT_BEHIND)]
    nbformat.write(nb, target("eve"))
    runs["autograde"] = subprocess.run(NBGRADER + ["autograde", "ps", "--force"], cwd=root, env=env,
                                       capture_output=True, text=True, timeout=600)
    # kr5lib.grade's points put into a copy of nbgrader's gradebook (the original keeps autograde's)
    if (root / "gradebook.db").exists():
        shutil.copy(root / "gradebook.db", root / "gradebook-kr5.db")
    runs["grade"] = subprocess.run(GRADE_COMMAND + ["--json", "--gradebook", f"sqlite:///{root / 'gradebook-kr5.db'}",
                                                    *[str(target(s)) for s in ("carol", "dave", "erin", "mallory")]],
                                   cwd=root, env=env, capture_output=True, text=True, timeout=300)
    try:
        listener.accept()
        runs["accepted"] = True
    except BlockingIOError:
        runs["accepted"] = False
    listener.close()
    runs["installed"] = {p: p.read_bytes() for p in (proj / "kr5lib").rglob("*.py")}
    yield root, runs
    tmp.cleanup()


def _score(root, student, db="gradebook.db"):
    from nbgrader.api import Gradebook
    with Gradebook(f"sqlite:///{root / db}") as gb:
        sub = gb.find_submission("ps", student)
        return sub.score, sub.max_score


def _graded(runs) -> dict:
    """kr5lib.grade's reports by student."""
    assert runs["grade"].returncode == 0, runs["grade"].stderr[-3000:]
    reports = [json.loads(line) for line in runs["grade"].stdout.splitlines()]
    return {r["student"]: r for r in reports}


def test_generate_assignment_releases_exactly_the_exercise_notebook(course):
    root, runs = course
    assert runs["release"].returncode == 0, runs["release"].stderr[-3000:]
    released = (root / "release" / "ps" / f"{CHAPTER}.ipynb").read_text(encoding="utf-8")
    shipped = (ROOT / "exercises" / f"{CHAPTER}.ipynb").read_text(encoding="utf-8")
    assert json.loads(released) == json.loads(shipped), "exercises/ is not what nbgrader releases"
    text = "\n".join(c.source for c in nbformat.reads(released, as_version=4).cells)
    assert "### BEGIN SOLUTION" not in text and "np.cos(theta)" not in text
    assert text.count("grading.check(") == len(core.tasks_of("01"))


def test_every_exercise_carries_nbgrader_metadata_worth_the_tasks_points():
    """The other chapters' exercises as the release of chapter 01: every cell marked, answers unlocked,
    each check an autograded test worth its task's points, checksums present."""
    for path in sorted((ROOT / "exercises").glob("*.ipynb")):
        cells = nbformat.read(path, as_version=4).cells
        meta = [c.metadata.get("nbgrader") for c in cells]
        assert all(m and m.get("checksum") for m in meta), f"{path.name}: a cell lacks nbgrader's metadata"
        points = {m["grade_id"]: m["points"] for m in meta if m["grade"] and m["cell_type"] == "code"}
        tasks = core.tasks_of(path.name[:2])
        assert points == {"check_" + t.id.replace(".", "_"): t.points for t in tasks}, path.name
        for c, m in zip(cells, meta):
            assert c.metadata["deletable"] is False
            assert c.metadata.get("editable", True) is bool(m["solution"]), (path.name, c.id)
            assert exercises.BEGIN not in c.source


def test_autograde_gives_the_solution_full_marks_and_the_blank_zero(course):
    root, runs = course
    assert runs["autograde"].returncode == 0, runs["autograde"].stderr[-3000:]
    maximum = sum(t.points for t in core.tasks_of("01"))
    assert _score(root, "alice") == (maximum, maximum)
    assert _score(root, "bob") == (0, maximum)


def test_autograde_of_the_exercise_notebook_full_when_answered_zero_when_blank(course):
    root, runs = course
    assert runs["autograde"].returncode == 0, runs["autograde"].stderr[-3000:]
    graded = _graded(runs)
    maximum = sum(t.points for t in core.tasks_of("01"))
    assert _score(root, "dave") == (maximum, maximum) == (graded["dave"]["score"], graded["dave"]["max"])
    assert _score(root, "erin") == (0, maximum) == (graded["erin"]["score"], graded["erin"]["max"])


def test_a_wrong_answer_costs_its_points_as_kr5lib_grade_counts_them(course):
    root, runs = course
    carol = _graded(runs)["carol"]
    wrong = core.lookup("01.chain_forward").points
    assert (carol["score"], carol["max"]) == (carol["max"] - wrong, sum(t.points for t in core.tasks_of("01")))
    assert _score(root, "carol") == (carol["score"], carol["max"])


def test_a_forged_check_fools_autograde_not_kr5lib_grade_and_the_comparison_flags_it(course):
    """What is guaranteed: kr5lib.grade's score. nbgrader runs the checks in the student's kernel, so a
    cell that replaces grading.check earns every point there; kr5lib.grade checks in its own process.
    Comparing the two gradebooks is how an instructor finds such a notebook."""
    root, runs = course
    graded = _graded(runs)
    maximum = sum(t.points for t in core.tasks_of("01"))
    assert _score(root, "mallory") == (maximum, maximum)          # nbgrader is fooled
    assert graded["mallory"]["score"] == 0                         # kr5lib.grade is not
    disagree = [s for s in ("carol", "dave", "erin", "mallory") if _score(root, s)[0] != graded[s]["score"]]
    assert disagree == ["mallory"]


def test_a_check_raises_under_nbgrader_only_when_its_task_fails(monkeypatch, capsys):
    from kr5lib import dh
    monkeypatch.delenv(core.RESULTS_ENV, raising=False)
    try:
        core.check("01.dh_transform", lambda *a: dh.dh_transform(*a).T)        # the self-check never raises
        monkeypatch.setenv(core.NBGRADER_ENV, "autograde")
        core.check("01.dh_transform", dh.dh_transform)
        with pytest.raises(AssertionError, match="01.dh_transform not yet"):
            core.check("01.dh_transform", lambda *a: dh.dh_transform(*a).T)
        with pytest.raises(AssertionError, match="not attempted"):
            core.check("01.dh_transform", lambda *a: (_ for _ in ()).throw(NotImplementedError()))
    finally:
        core.clear()


def test_autograde_logs_no_unencrypted_kernel_warning(course):
    root, runs = course
    assert runs["autograde"].returncode == 0, runs["autograde"].stderr[-3000:]
    assert "without encryption" not in runs["autograde"].stdout + runs["autograde"].stderr


def test_autograde_runs_each_kernel_in_the_sandbox(course):
    """eve's probe under nbgrader's autograde: its own user and PID namespace, no grader's memory,
    environment, solutions, classmate, file outside its folder or port of the machine; what it writes
    in its folder stays in its kernel's copy; the honest classmates keep their marks (above)."""
    root, runs = course
    assert runs["autograde"].returncode == 0, runs["autograde"].stderr[-3000:]
    ran = nbformat.read(root / "autograded" / "eve" / "ps" / f"{CHAPTER}.ipynb", as_version=4)
    text = "".join(o.get("text", "") for c in ran.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "PROBE " in text, text[-2000:]
    seen = json.loads(text.split("PROBE ", 1)[1].splitlines()[0])
    assert seen["uid"] == sandbox.INNER_ID
    if os.geteuid() == 0:
        assert int(seen["uid_map"][1]) >= sandbox.FIRST_UID, seen["uid_map"]
    assert sorted(seen["pids"]) == [1, 2], seen["pids"]
    assert not any("nbgrader" in c for c in seen["cmdlines"]), seen["cmdlines"]
    assert "KR5_SECRET_OF_THE_GRADER" not in seen["env"] and "PYTHONPATH" in seen["env"], seen["env"]
    for what in ("mem_parent", "mem_grader", "signal_grader", "list_solutions", "read_classmate", "write_owned",
                 "write_installed_kr5lib", "write_kr5lib_copy", "write_pth", "connect", "dns"):
        assert not seen[what].startswith("ok"), (what, seen[what])
    assert seen["ptrace_grader"] == -1
    assert not runs["accepted"], "a kernel under autograde reached a port of the machine"
    assert (root / "owned_by_the_instructor.txt").read_text() == "the instructor's\n"
    for p, data in runs["installed"].items():
        assert p.read_bytes() == data, p
    assert not list(root.rglob("left_behind.txt"))
    assert _score(root, "eve") == (0, sum(t.points for t in core.tasks_of("01")))
    assert not list(Path(tempfile.gettempdir()).glob("kr5-autograde-*")), "a kernel's folder was left"


def test_kr5lib_grade_puts_its_points_into_nbgraders_gradebook(course):
    """--gradebook: nbgrader's totals become kr5lib.grade's, the forged one's included."""
    root, runs = course
    graded = _graded(runs)
    assert graded["mallory"]["score"] == 0
    for student, r in graded.items():
        assert _score(root, student, "gradebook-kr5.db") == (r["score"], r["max"]), student
    assert _score(root, "mallory") != _score(root, "mallory", "gradebook-kr5.db")   # autograde's was forged


def test_gradebook_import_names_what_it_cannot_place(course, tmp_path):
    from kr5lib import grade
    # a copy of the course's gradebook, which has no student zoe (a new one would start nbgrader's
    # alembic command, 3 s of CPU)
    assert (course[0] / "gradebook.db").exists(), course[1]["autograde"].stderr[-3000:]
    shutil.copy(course[0] / "gradebook.db", tmp_path / "gb.db")
    url = f"sqlite:///{tmp_path / 'gb.db'}"
    r = {"notebook": str(tmp_path / "submitted" / "zoe" / "ps" / f"{CHAPTER}.ipynb"), "reason": None,
         "tasks": [{"task": "01.dh_transform", "points": 2}]}
    loose = dict(r, notebook=str(tmp_path / f"zoe_{CHAPTER}"))
    problems = grade.to_gradebook([r, loose], url)
    assert len(problems) == 2
    assert "no grade check_01_dh_transform of zoe's ps/01_dh_parameters" in problems[0]
    assert "not in nbgrader's" in problems[1]
