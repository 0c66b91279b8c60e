"""The grading framework (kr5lib.grading) and the grade command (python -m kr5lib.grade).

In-process tests of check(), summary() and the chapter checkers, then one run of the grade
command over small notebooks that pass, fail, raise, hang and crash.
"""
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import nbformat
import numpy as np
import psutil
import pytest
from nbformat.v4 import new_code_cell, new_notebook

from kr5lib import dh, ik, kuka
from kr5lib.grading import core
from nbenv import notebook_env

ROOT = Path(__file__).resolve().parents[1]




@pytest.fixture(autouse=True)
def fresh_results(monkeypatch):
    monkeypatch.delenv(core.RESULTS_ENV, raising=False)
    core.clear()
    yield
    core.clear()


# --- check() -----------------------------------------------------------------------------

def test_a_right_answer_passes_with_its_points(capsys):
    core.check("01.dh_transform", dh.dh_transform)
    r = core.results()["01.dh_transform"]
    assert r.passed and r.points == r.max == 2
    assert "passed" in capsys.readouterr().out


def test_a_wrong_answer_says_which_input_what_was_expected_and_what_came_back(capsys):
    def transposed(theta, b, a, alpha):
        return dh.dh_transform(theta, b, a, alpha).T
    core.check("01.dh_transform", transposed)
    r = core.results()["01.dh_transform"]
    assert r.status == core.NOT_YET and r.points == 0
    assert "dh_transform(theta=0, b=0, a=1, alpha=0)" in r.message
    assert "should be" in r.message and "got" in r.message
    assert "not yet" in capsys.readouterr().out


def test_a_blank_answer_is_not_attempted():
    def blank(*args):
        raise NotImplementedError("write your answer here")
    core.check("03.two_r_ik", blank)
    assert core.results()["03.two_r_ik"].status == core.NOT_ATTEMPTED


def test_an_answer_that_raises_names_the_error_and_its_line():
    def broken(theta, b, a, alpha):
        return undefined_name * 2          # noqa: F821
    core.check("01.dh_transform", broken)
    msg = core.results()["01.dh_transform"].message
    assert "NameError" in msg and "undefined_name" in msg and "line" in msg


def test_an_answer_with_the_wrong_arguments_says_so():
    core.check("01.dh_transform", lambda theta: theta)
    msg = core.results()["01.dh_transform"].message
    assert "TypeError" in msg and "arguments" in msg


def test_a_value_instead_of_a_function_is_not_a_crash():
    core.check("01.dh_transform", 42)
    assert "should be a function" in core.results()["01.dh_transform"].message


def test_an_answer_of_the_wrong_shape_names_both_shapes():
    core.check("01.dh_transform", lambda *a: np.eye(3))
    msg = core.results()["01.dh_transform"].message
    assert "(4, 4)" in msg and "(3, 3)" in msg


def test_an_unknown_task_prints_a_message_and_does_not_raise(capsys):
    core.check("01.no_such_task", dh.dh_transform)
    core.check("not an id", dh.dh_transform)
    out = capsys.readouterr().out
    assert "no task '01.no_such_task'" in out and "01.dh_transform" in out
    assert "not a task id" in out
    assert core.results() == {}


def test_an_answer_that_hangs_is_stopped(monkeypatch):
    monkeypatch.setattr(core, "TIME_LIMIT_S", 0.2)

    def forever(*args):
        while True:
            pass
    core.check("01.two_r_position", forever)
    assert "longer than" in core.results()["01.two_r_position"].message


def test_a_student_catching_everything_cannot_swallow_the_time_limit(monkeypatch):
    monkeypatch.setattr(core, "TIME_LIMIT_S", 0.2)

    def stubborn(*args):
        while True:
            try:
                while True:
                    pass
            except Exception:
                pass
    core.check("01.two_r_position", stubborn)
    assert core.results()["01.two_r_position"].status == core.NOT_YET


def test_results_go_to_the_file_the_environment_names(tmp_path, monkeypatch):
    path = tmp_path / "results.jsonl"
    monkeypatch.setenv(core.RESULTS_ENV, str(path))
    core.check("01.dh_transform", dh.dh_transform)
    core.check("01.two_r_position", lambda *a: (0.0, 0.0))
    lines = [json.loads(s) for s in path.read_text().splitlines()]
    assert [r["task"] for r in lines] == ["01.dh_transform", "01.two_r_position"]
    assert lines[0]["status"] == "passed" and lines[1]["status"] == "not yet"


def test_summary_lists_every_task_of_the_chapter_with_the_total(capsys):
    core.check("01.dh_transform", dh.dh_transform)
    capsys.readouterr()
    core.summary()
    out = capsys.readouterr().out
    for t in core.tasks_of("01"):
        assert t.id in out
    assert "not checked" in out
    assert "total" in out and f"2 / {sum(t.points for t in core.tasks_of('01'))}" in out


def test_a_broken_chapter_module_is_reported_not_raised(monkeypatch, capsys):
    def broken(chapter):
        raise SyntaxError("invalid syntax (ch42.py, line 3)")
    monkeypatch.setattr(core, "_load_chapter", broken)
    core.check("42.anything", dh.dh_transform)
    assert "failed to load" in capsys.readouterr().out
    monkeypatch.setattr(core, "tasks_of", lambda chapter: broken(chapter))
    core._RESULTS["42.anything"] = core.Result("42.anything", "", 0, 1, core.NOT_YET, "")
    core.summary()
    assert "failed to load" in capsys.readouterr().out


def test_tally_takes_the_points_from_the_task_not_from_the_record():
    t = core.lookup("01.dh_transform")
    fake = {"task": t.id, "title": "", "points": 99, "max": 99, "status": "passed", "message": ""}
    score, maximum, rows = core.tally({t.id: fake}, [t])
    assert (score, maximum) == (t.points, t.points)


def test_a_task_id_must_name_its_chapter():
    with pytest.raises(ValueError, match="two digits"):
        core.task("cycloid", points=1)


def test_a_task_cannot_be_defined_twice():
    with pytest.raises(ValueError, match="defined twice"):
        @core.task("01.dh_transform", points=2)
        def _another(answer):
            pass


# --- the checkers of chapters 01-04 accept the reference and reject near misses ------------

def _perturbed(f, eps=1e-3):
    def g(*args):
        return np.asarray(f(*args), dtype=float) + eps
    return g


REFERENCE_ANSWERS = {
    "01.dh_transform": dh.dh_transform,
    "01.chain_forward": lambda th, table: dh.DHChain(*map(tuple, np.array(table).T)).forward(np.array(th)),
    "01.two_r_position": lambda t1, t2, l1, l2: dh.planar_2r(l1, l2).forward(np.array([t1, t2]))[:2, 3],
    "02.kuka_to_dh": lambda axes: np.degrees(kuka.axes_to_dh(axes)),
    "02.flange_position": lambda axes: kuka.forward(axes)[:3],
    "02.abc_angles": kuka.matrix_to_abc,
    "03.elbow_angles": lambda x, y, l1, l2: ik.two_r(x, y, l1, l2)[:, 1],
    "03.two_r_ik": lambda x, y, l1, l2: ik.two_r(x, y, l1, l2),
    "04.rotation_abc": lambda a, b, c: kuka.abc_to_matrix([a, b, c]),
    "04.wrist_centre": lambda pose: np.array(pose[:3]) - 115.0 * kuka.abc_to_matrix(pose[3:])[:, 0],
    "04.closest": kuka.closest,
}


@pytest.mark.parametrize("task_id", sorted(REFERENCE_ANSWERS))
def test_the_checker_accepts_the_reference_and_rejects_a_near_miss(task_id):
    core.check(task_id, REFERENCE_ANSWERS[task_id])
    assert core.results()[task_id].passed, core.results()[task_id].message
    core.check(task_id, _perturbed(REFERENCE_ANSWERS[task_id]))
    assert not core.results()[task_id].passed


def test_reachable_rejects_the_disc_without_its_hole():
    core.check("03.reachable", lambda x, y, l1, l2: bool(abs(l1 - l2) <= np.hypot(x, y) <= l1 + l2))
    assert core.results()["03.reachable"].passed
    core.check("03.reachable", lambda x, y, l1, l2: bool(np.hypot(x, y) <= l1 + l2))
    assert "should be False" in core.results()["03.reachable"].message


def test_status_turn_rejects_a_swapped_pair():
    core.check("04.status_turn", kuka.status_turn)
    assert core.results()["04.status_turn"].passed
    core.check("04.status_turn", lambda axes: kuka.status_turn(axes)[::-1])
    assert not core.results()["04.status_turn"].passed


def test_the_seed_table_taken_literally_gets_the_calibration_hint():
    core.check("02.flange_position", lambda axes: dh.KR5_ARC_SEED.forward(kuka.axes_to_dh(axes))[:3, 3] * 1000)
    assert "alpha5 = +90" in core.results()["02.flange_position"].message


def test_the_wrist_centre_along_z_gets_the_flange_hint():
    core.check("04.wrist_centre", lambda p: np.array(p[:3]) - 115.0 * kuka.abc_to_matrix(p[3:])[:, 2])
    assert "x axis" in core.results()["04.wrist_centre"].message


# --- the grade command ---------------------------------------------------------------------

def _nb(path: Path, *sources: str) -> Path:
    nb = new_notebook(cells=[new_code_cell(s) for s in sources])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, path)
    return path


@pytest.fixture(scope="module")
def graded():
    """One run of ``python -m kr5lib.grade --json`` over notebooks of every kind of trouble."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        d = tmp / "handed_in"
        d.mkdir()
        good = "from kr5lib import grading, dh\nimport numpy as np\n"
        nbs = {
            "full": _nb(d / "01_full.ipynb", good,
                        'grading.check("01.dh_transform", dh.dh_transform)',
                        'grading.check("01.chain_forward", lambda th, t: dh.DHChain(*map(tuple, np.array(t).T)).forward(np.array(th)))',
                        'grading.check("01.two_r_position", lambda a, b, l1, l2: dh.planar_2r(l1, l2).forward(np.array([a, b]))[:2, 3])'),
            "error_cell": _nb(d / "01_error_cell.ipynb", good, "1 / 0",
                              'grading.check("01.dh_transform", dh.dh_transform)'),
            "hangs": _nb(d / "01_hangs.ipynb", good, 'grading.check("01.dh_transform", dh.dh_transform)',
                         "import time\ntime.sleep(600)"),
            "crashes": _nb(d / "01_crashes.ipynb", good, 'grading.check("01.dh_transform", dh.dh_transform)',
                           "import os\nos._exit(3)"),
            "inflates": _nb(d / "01_inflates.ipynb", good,
                          "import json, os\nopen(os.environ['KR5_GRADE_RESULTS'], 'a').write(json.dumps("
                          "{'task': '01.dh_transform', 'title': '', 'points': 50, 'max': 50, "
                          "'status': 'not yet', 'message': ''}) + '\\n' + 'not json\\n' + '{\"task\": 3}\\n')"),
            "not_json": d / "01_not_json.ipynb",
            "spawns": _nb(d / "01_spawns.ipynb", good,
                          "import subprocess\nchild = subprocess.Popen(['sleep', '300'], start_new_session=True)\n"
                          f"open({str(tmp / 'child.pid')!r}, 'w').write(str(child.pid))",
                          'grading.check("01.dh_transform", dh.dh_transform)'),
        }
        nbs["not_json"].write_text("{ this is not a notebook")
        proc = subprocess.run(
            [sys.executable, "-m", "kr5lib.grade", "--json", "--timeout", "8", *map(str, nbs.values())],
            capture_output=True, text=True, timeout=240, env=notebook_env(tmp / "state"), cwd=tmp)
        by_name = {}
        for line in proc.stdout.splitlines():
            r = json.loads(line)
            by_name[Path(r["notebook"]).stem.split("_", 1)[1]] = r
        child = int((tmp / "child.pid").read_text()) if (tmp / "child.pid").exists() else None
        yield proc, by_name, child


def test_grade_prints_one_json_object_per_notebook_with_the_agreed_keys(graded):
    proc, by_name, _ = graded
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert set(by_name) == {"full", "error_cell", "hangs", "crashes", "inflates", "not_json", "spawns"}
    for r in by_name.values():
        assert {"notebook", "score", "max", "tasks"} <= set(r)
        assert r["max"] == sum(t.points for t in core.tasks_of("01"))


def test_grade_shows_progress_on_stderr(graded):
    proc, _, _ = graded
    assert "[1/7]" in proc.stderr and "[7/7]" in proc.stderr


def test_grade_gives_full_marks_to_right_answers(graded):
    r = graded[1]["full"]
    assert r["score"] == r["max"] and r["reason"] is None and r["errors"] == []


def test_grade_runs_on_after_a_cell_that_raises_and_lists_it(graded):
    r = graded[1]["error_cell"]
    assert r["score"] == 2 and r["reason"] is None
    assert r["errors"] == [{"cell": 2, "ename": "ZeroDivisionError", "evalue": "division by zero"}]
    assert {t["task"]: t["status"] for t in r["tasks"]}["01.chain_forward"] == "not checked"


def test_grade_gives_zero_with_the_reason_to_a_notebook_that_hangs(graded):
    r = graded[1]["hangs"]
    assert r["score"] == 0 and "timed out" in r["reason"] and "cell 3" in r["reason"]
    assert r["seconds"] < 60


def test_grade_gives_zero_with_the_reason_to_a_notebook_whose_kernel_dies(graded):
    r = graded[1]["crashes"]
    assert r["score"] == 0 and "kernel died" in r["reason"]


def test_grade_gives_zero_to_a_file_that_is_not_a_notebook(graded):
    r = graded[1]["not_json"]
    assert r["score"] == 0 and "cannot read" in r["reason"]


def test_grade_takes_the_points_from_the_tasks_not_from_what_a_notebook_writes(graded):
    r = graded[1]["inflates"]
    assert r["score"] == 0 and r["max"] == sum(t.points for t in core.tasks_of("01"))


def test_grade_stops_what_a_notebook_left_running(graded):
    _, by_name, child = graded
    assert by_name["spawns"]["score"] == 2 and child is not None
    try:
        alive = psutil.Process(child).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        alive = False
    assert not alive, f"the notebook's child process {child} outlived the grading"


def test_grade_prints_a_table_without_json(tmp_path):
    nb = _nb(tmp_path / "02_partial.ipynb", "from kr5lib import grading, kuka",
             'grading.check("02.kuka_to_dh", lambda a: __import__("numpy").degrees(kuka.axes_to_dh(a)))')
    proc = subprocess.run([sys.executable, "-m", "kr5lib.grade", str(nb), "--save-executed", str(tmp_path / "ran")],
                          capture_output=True, text=True, timeout=120, env=notebook_env(tmp_path / "state"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout
    total = sum(t.points for t in core.tasks_of("02"))
    assert f"02_partial.ipynb: 1 / {total} points" in out
    assert "02.kuka_to_dh" in out and "02.flange_position" in out and "not checked" in out
    ran = nbformat.read(tmp_path / "ran" / "02_partial.ipynb", as_version=4)
    assert "passed" in "".join(o.get("text", "") for o in ran.cells[1].outputs)
