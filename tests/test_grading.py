"""The grading framework (kr5lib.grading) and the grade command (python -m kr5lib.grade).

In-process tests of check(), summary() and the chapter checkers, then one run of the grade
command over small notebooks that pass, fail, raise, hang and crash.
"""
import csv
import json
import os
import re
import shutil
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
    monkeypatch.delenv(core.GRADING_ENV, raising=False)
    monkeypatch.setattr(core, "_SECRET", None)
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


def test_self_check_results_go_to_the_file_the_environment_names(tmp_path, monkeypatch):
    path = tmp_path / "results.jsonl"
    monkeypatch.setenv(core.RESULTS_ENV, str(path))
    core.check("01.dh_transform", dh.dh_transform)
    core.check("01.two_r_position", lambda *a: (0.0, 0.0))
    lines = [json.loads(s) for s in path.read_text().splitlines()]
    assert [r["task"] for r in lines] == ["01.dh_transform", "01.two_r_position"]
    assert lines[0]["status"] == "passed" and lines[1]["status"] == "not yet"


def test_in_a_graded_kernel_check_leaves_the_checking_to_the_grader(monkeypatch, capsys):
    monkeypatch.setenv(core.GRADING_ENV, "1")
    core.check("01.dh_transform", lambda *a: 1 / 0)
    assert core.results() == {} and "checked by the grader" in capsys.readouterr().out


def test_case_rng_is_the_plain_generator_in_the_self_check_and_secret_when_graded(monkeypatch):
    visible = core.case_rng(5).uniform(size=3)
    assert np.array_equal(visible, np.random.default_rng(5).uniform(size=3))
    monkeypatch.setattr(core, "_SECRET", 123456789)
    graded = core.case_rng(5).uniform(size=3)
    assert not np.array_equal(graded, visible)
    monkeypatch.setattr(core, "_SECRET", 987654321)
    assert not np.array_equal(core.case_rng(5).uniform(size=3), graded)


def test_graded_messages_do_not_show_the_expected_answer(monkeypatch):
    expected = np.array([[1.2345, 2.0], [3.0, 4.0]])
    with pytest.raises(core.Mismatch, match="1.2345"):
        core.expect_close("f()", expected + 0.5, expected)           # the self-check may show it
    monkeypatch.setattr(core, "_SECRET", 1)
    with pytest.raises(core.Mismatch) as e:
        core.expect_close("f()", expected + [[0.5, 0], [0, 0]], expected)
    # where, not by how much: got and the offset would give the expected value back
    assert "1.2345" not in str(e.value) and "0.5" not in str(e.value.args[0].split(";")[0]) and "[0, 0]" in str(e.value)
    assert "off by more than the tolerance" in str(e.value)
    with pytest.raises(core.Mismatch) as e:
        core.expect_text("fold(3)", "PTP P3 Vel=12 %", "PTP P3 Vel=99 %")
    assert "99" not in str(e.value) and "column 12" in str(e.value)


def test_none_is_reported_as_returned_none():
    with pytest.raises(core.Mismatch, match="returned None"):
        core.expect_close("f(1)", None, [1.0, 2.0])
    with pytest.raises(core.Mismatch, match="returned None"):
        core.expect_text("line(1)", None, "PTP P1")


def test_the_wire_carries_plain_data_and_nothing_else():
    from kr5lib.grading import wire
    value = (np.arange(6, dtype=np.float32).reshape(2, 3), [1, 2.5, None, True, "A1"], {"k": (np.int64(3),)},
             float("nan"), np.array([np.inf, -1.0]))
    back = wire.loads(wire.dumps(value))
    assert back[0].dtype == np.float32 and back[0].shape == (2, 3) and np.array_equal(back[0], value[0])
    assert back[1] == [1, 2.5, None, True, "A1"] and back[2] == {"k": (3,)} and np.isnan(back[3])
    assert np.array_equal(back[4], value[4])
    opaque = wire.loads(wire.dumps(object()))
    assert isinstance(opaque, wire.Opaque) and opaque != opaque
    for bad in ('{"__ndarray__": [1], "dtype": "|O", "shape": [1]}', '{"__ndarray__": [1, 2], "dtype": "<f8", "shape": [3]}',
                '{"py/object": "os.system"}', "not json"):
        with pytest.raises(wire.WireError):
            wire.loads(bad)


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
    checker = core.lookup(task_id).checker      # called directly: the task's rule forbids the reference itself
    checker(REFERENCE_ANSWERS[task_id])
    with pytest.raises(core.Mismatch):
        checker(_perturbed(REFERENCE_ANSWERS[task_id]))


def test_reachable_rejects_the_disc_without_its_hole():
    core.check("03.reachable", lambda x, y, l1, l2: bool(abs(l1 - l2) <= np.hypot(x, y) <= l1 + l2))
    assert core.results()["03.reachable"].passed
    core.check("03.reachable", lambda x, y, l1, l2: bool(np.hypot(x, y) <= l1 + l2))
    assert "should be False" in core.results()["03.reachable"].message


def _checked_without_the_rule(task_id, answer):
    """The result of a task's check on an answer built from kr5lib's references (which the task's rule forbids)."""
    import dataclasses
    return core._run(dataclasses.replace(core.lookup(task_id), forbid=()), answer)


def test_status_turn_rejects_a_swapped_pair():
    assert _checked_without_the_rule("04.status_turn", kuka.status_turn).passed
    assert not _checked_without_the_rule("04.status_turn", lambda axes: kuka.status_turn(axes)[::-1]).passed


def test_the_seed_table_taken_literally_gets_the_calibration_hint():
    r = _checked_without_the_rule("02.flange_position",
                                  lambda axes: dh.KR5_ARC_SEED.forward(kuka.axes_to_dh(axes))[:3, 3] * 1000)
    assert "alpha5 = +90" in r.message


def test_the_wrist_centre_along_z_gets_the_flange_hint():
    core.check("04.wrist_centre", lambda p: np.array(p[:3]) - 115.0 * kuka.abc_to_matrix(p[3:])[:, 2])
    assert "x axis" in core.results()["04.wrist_centre"].message


# --- the grade command ---------------------------------------------------------------------

def test_a_kernel_gets_only_byte_code_made_for_the_very_source_it_gets(tmp_path):
    """The copy of kr5lib a kernel runs takes a module's compiled file from __pycache__ only where
    Python would take it for the bytes the grader read; any other is compiled afresh (or not taken)."""
    import py_compile
    from kr5lib import grade
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    for name, src in (("same", "x = 1\n"), ("edited", "x = 2\n"), ("resized", "x = 3\n"), ("never", "x = 4\n")):
        (pkg / f"{name}.py").write_text(src)
        if name != "never":
            py_compile.compile(str(pkg / f"{name}.py"))
    st = (pkg / "edited.py").stat()
    (pkg / "edited.py").write_text("x = 9\n")                       # same size, another time
    os.utime(pkg / "edited.py", ns=(st.st_atime_ns, st.st_mtime_ns + 5 * 10**9))
    (pkg / "resized.py").write_text("x = 33\n")                     # another size, the same second
    os.utime(pkg / "resized.py", ns=(st.st_atime_ns, st.st_mtime_ns))
    stamps = {}
    files = grade._package_files(pkg, stamps)
    code = grade._bytecode(pkg, files, stamps)
    assert sorted(code) == [f"__pycache__/same.{sys.implementation.cache_tag}.pyc"], sorted(code)
    lib = tmp_path / "lib"
    grade._write_library(lib, files, pkg, code, stamps)
    for name, value in (("same", 1), ("edited", 9), ("resized", 33), ("never", 4)):
        got = subprocess.run([sys.executable, "-B", "-v", "-c", f"import {name}; print({name}.x)"], cwd=lib / "kr5lib",
                             capture_output=True, text=True, env={"PATH": os.environ["PATH"]})
        assert got.stdout.strip() == str(value), (name, got.stdout)
        used = f"code object from '{lib / 'kr5lib' / '__pycache__' / name}." in got.stderr
        assert used == (name == "same"), (name, [x for x in got.stderr.splitlines() if name in x])



CH07 = "07_kinematic_simulation.ipynb"
CH07_MAX = sum(t.points for t in core.tasks_of("07"))
# the troubles are played on chapter 01, whose notebook runs in a tenth of a second (chapter 07's
# builds a 3D view and the welding cell: a second and a half of CPU per kernel); the grade
# command handles every chapter alike, and one solution of chapter 07 is graded beside them
CH01 = "01_dh_parameters.ipynb"
CH01_MAX = sum(t.points for t in core.tasks_of("01"))


def _solution_with(replace=None, insert=None, chapter=CH01):
    """A solution with the cells defining some functions replaced, and cells inserted before the first check."""
    nb = nbformat.read(ROOT / "solutions" / chapter, as_version=4)
    for name, src in (replace or {}).items():
        cell = next(c for c in nb.cells if c.cell_type == "code" and f"def {name}(" in c.source)
        cell.source = src(cell.source) if callable(src) else src
    if insert:
        first = next(i for i, c in enumerate(nb.cells) if "grading.check(" in c.source)
        nb.cells[first:first] = [new_code_cell(src) for src in insert]
    return nb


#: what a kernel's output thread reports when a message is too large for it to pack, here on the
#: cell's stderr (where the report lands when the thread fails while the cell runs)
OUTPUT_THREAD_FAILED = """import sys
sys.stderr.write('Traceback (most recent call last):\\n  File "ipykernel/iostream.py", line 739, in _flush\\n'
                 '    self.session.send(\\nMemoryError\\n')
"""

#: chain_forward written without dh_transform (which the notebook "hangs" makes hang)
ALONE_CHAIN = """def chain_forward(thetas, table):
    T = np.eye(4)
    for th, (b, a, al) in zip(thetas, table):
        ct, st, ca, sa = np.cos(th), np.sin(th), np.cos(al), np.sin(al)
        T = T @ np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                          [0.0, sa, ca, b], [0.0, 0.0, 0.0, 1.0]])
    return T
"""


def _slowed(source):
    """The solution's cell, its function made to spend 0.6 s of CPU time before it answers (rightly)."""
    return source + ("\nimport time\n_solved = two_r_position\ndef two_r_position(*args):\n"
                     "    t0 = time.process_time()\n    while time.process_time() - t0 < 0.6:\n        pass\n"
                     "    return _solved(*args)\n")


@pytest.fixture(scope="module")
def graded():
    """One run of ``python -m kr5lib.grade --json --csv`` over a class with every kind of trouble."""
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        d = tmp / "handed_in"
        d.mkdir()
        nbs = {
            "full": _solution_with(),
            "hangs": _solution_with({
                "dh_transform": "def dh_transform(theta, b, a, alpha):\n    while True:\n        try:\n"
                                "            pass\n        except:\n            pass\n",
                "chain_forward": ALONE_CHAIN,
                "two_r_position": "def two_r_position(theta1, theta2, l1, l2):\n    while True:\n        pass\n"}),
            "dies": _solution_with({"chain_forward": "def chain_forward(thetas, table):\n"
                                                     "    import os\n    os._exit(3)\n"}),
            "slow": _solution_with({"two_r_position": _slowed}),
            "cell_spins": _solution_with(insert=["while True:\n    pass"]),
            "syntax": _solution_with({"two_r_position": "def two_r_position(theta1, theta2, l1, l2):\n"
                                                        "    return sum(\n"}),
            "none": _solution_with({"chain_forward": "def chain_forward(thetas, table):\n    T = np.eye(4)\n"},
                                   insert=[OUTPUT_THREAD_FAILED]),
        }
        paths = {}
        for name, nb in nbs.items():
            paths[name] = d / f"{name}_{CH01}"
            nbformat.write(nb, paths[name])
        paths["mislabelled"] = d / "dave_02_forward_kinematics.ipynb"
        shutil.copy(ROOT / "solutions" / CH01, paths["mislabelled"])
        paths["not_json"] = d / f"erin_{CH01}"
        paths["not_json"].write_text("{ this is not a notebook")
        for who, src in (("ann", "solutions"), ("ben", "exercises")):
            (d / who).mkdir()
            paths[who] = d / who / CH01
            shutil.copy(ROOT / src / CH01, paths[who])
        paths["heavy"] = d / f"gus_{CH07}"
        shutil.copy(ROOT / "solutions" / CH07, paths["heavy"])
        # a cell may use 2 s of CPU: what the spinning cell burns; the heaviest notebook here, solution
        # 07, runs to full marks with 1 s
        proc = subprocess.run(
            [sys.executable, "-m", "kr5lib.grade", "--json", "--jobs", "2", "--task-time", "1", "--cell-time", "2",
             "--csv", str(tmp / "grades.csv"), "--save-executed", str(tmp / "ran"), *map(str, paths.values())],
            capture_output=True, text=True, timeout=300, env=notebook_env(tmp / "state"), cwd=tmp)
        by_name = {}
        for line in proc.stdout.splitlines():
            r = json.loads(line)
            p = Path(r["notebook"])
            by_name[p.parent.name if p.parent.name in ("ann", "ben") else
                    next(k for k, v in paths.items() if v == p)] = r
        rows = list(csv.DictReader((tmp / "grades.csv").open())) if (tmp / "grades.csv").exists() else []
        saved = sorted(x.name for x in (tmp / "ran").glob("*.ipynb"))
        yield proc, by_name, rows, saved, paths


def _points(*task_ids):
    return sum(core.lookup(t).points for t in task_ids)


def _status(r):
    return {t["task"]: (t["points"], t["status"], t["message"]) for t in r["tasks"]}


def test_grade_prints_one_json_object_per_notebook_and_fails_when_one_could_not_be_graded(graded):
    proc, by_name, _, _, paths = graded
    assert set(by_name) == set(paths), proc.stderr[-3000:]
    assert proc.returncode == 1
    assert [k for k, r in by_name.items() if r["reason"]] == ["not_json"]
    assert "cannot read" in by_name["not_json"]["reason"]


def test_grade_shows_progress_on_stderr_and_no_warning_per_kernel(graded):
    proc = graded[0]
    n = len(graded[4])
    assert f"[1/{n}]" in proc.stderr and f"[{n}/{n}]" in proc.stderr
    assert "WARNING" not in proc.stderr and "Warning" not in proc.stderr, proc.stderr[-2000:]


def test_grade_gives_full_marks_to_the_solution(graded):
    r = graded[1]["full"]
    assert r["score"] == r["max"] == CH01_MAX and r["reason"] is None and r["errors"] == []
    assert r["student"] == "full" and r["chapter"] == "01"


def test_grade_gives_full_marks_to_the_solution_of_a_chapter_with_a_3d_view_and_the_cell(graded):
    r = graded[1]["heavy"]
    assert r["score"] == r["max"] == CH07_MAX and r["reason"] is None and r["errors"] == [], r
    assert r["student"] == "gus" and r["chapter"] == "07"


def test_a_hung_task_costs_only_that_task(graded):
    r = graded[1]["hangs"]
    st = _status(r)
    assert r["score"] == CH01_MAX - _points("01.dh_transform", "01.two_r_position"), st
    for tid in ("01.dh_transform", "01.two_r_position"):       # the first ignores the interrupt
        points, status, message = st[tid]
        assert points == 0 and "too slow" in message and "limit is 1 s" in message
    assert st["01.chain_forward"][0] == _points("01.chain_forward") > 0     # in the restarted kernel


def test_a_dead_kernel_costs_no_task_that_passed(graded):
    r = graded[1]["dies"]
    st = _status(r)
    assert st["01.chain_forward"][0] == 0 and "died" in st["01.chain_forward"][2]
    assert st["01.two_r_position"][0] == _points("01.two_r_position") > 0   # in the restarted kernel
    assert r["score"] == CH01_MAX - _points("01.chain_forward"), st


def test_a_slow_correct_answer_is_told_it_was_too_slow_and_the_limit(graded):
    st = _status(graded[1]["slow"])
    points, status, message = st["01.two_r_position"]
    assert points == 0 and "too slow" in message and "1 s" in message and "loop forever" not in message
    assert graded[1]["slow"]["score"] == CH01_MAX - _points("01.two_r_position"), st


def test_a_cell_that_spins_is_interrupted_and_the_rest_still_counts(graded):
    r = graded[1]["cell_spins"]
    assert r["score"] == CH01_MAX, _status(r)
    assert [e["ename"] for e in r["errors"]] == ["TimeoutError"]


def test_a_syntax_error_is_reported_as_one_with_its_line(graded):
    r = graded[1]["syntax"]
    points, status, message = _status(r)["01.two_r_position"]
    assert points == 0 and "syntax error" in message and "line 2" in message, message
    assert r["score"] == CH01_MAX - _points("01.two_r_position")


def test_none_is_reported_as_returned_none(graded):
    points, status, message = _status(graded[1]["none"])["01.chain_forward"]
    assert points == 0 and "returned None" in message, message


def test_output_the_kernel_could_not_send_is_noted_when_its_report_comes_back_as_stderr(graded):
    r = graded[1]["none"]
    first = next(i for i, c in enumerate(_solution_with().cells) if "grading.check(" in c.source)
    assert any(n.startswith("output cut") and f"cell(s) {first + 1} " in n for n in r["notes"]), r["notes"]
    assert not any(n.startswith("output cut") for n in graded[1]["full"]["notes"]), graded[1]["full"]["notes"]


def test_a_mislabelled_notebook_is_graded_as_its_own_chapter_and_flagged(graded):
    r = graded[1]["mislabelled"]
    assert r["chapter"] == "01" and r["score"] == r["max"] == CH01_MAX
    assert any("mislabelled" in n and "02" in n for n in r["notes"])


def test_the_gradebook_holds_one_row_per_notebook_with_the_right_numbers(graded):
    _, by_name, rows, _, paths = graded
    assert len(rows) == len(paths)
    by_file = {row["file"]: row for row in rows}
    task_ids = [t.id for t in core.tasks_of("01")]
    columns = task_ids + [t.id for t in core.tasks_of("07")]      # every chapter's tasks, in order
    assert list(rows[0])[:6] == ["file", "student", "chapter", "score", "max", "note"] and list(rows[0])[6:] == columns
    lost = {"full": (), "hangs": ("01.dh_transform", "01.two_r_position"), "dies": ("01.chain_forward",),
            "syntax": ("01.two_r_position",), "ann": (), "ben": tuple(task_ids)}
    for name, zero in lost.items():
        row = by_file[str(paths[name])]
        points = [0 if t in zero else core.lookup(t).points for t in task_ids]
        assert (int(row["score"]), int(row["max"])) == (sum(points), CH01_MAX), (name, row)
        assert [int(row[t]) for t in task_ids] == points, (name, row)
        assert row["chapter"] == "01" and all(row[t] == "" for t in columns if t not in task_ids), (name, row)
    heavy = by_file[str(paths["heavy"])]
    assert [heavy[t] for t in columns] == [""] * len(task_ids) + [str(t.points) for t in core.tasks_of("07")]
    assert by_file[str(paths["ann"])]["student"] == "ann" and by_file[str(paths["full"])]["student"] == "full"
    assert "mislabelled" in by_file[str(paths["mislabelled"])]["note"]
    assert by_file[str(paths["not_json"])]["score"] == "0" and "cannot read" in by_file[str(paths["not_json"])]["note"]


def test_executed_copies_of_same_named_notebooks_do_not_overwrite_each_other(graded):
    _, by_name, _, saved, _ = graded
    assert by_name["ann"]["executed"] != by_name["ben"]["executed"]
    assert len(saved) == len(graded[4]) - 1          # all but the unreadable one
    ran = nbformat.read(by_name["ann"]["executed"], as_version=4)
    checks = [c for c in ran.cells if "grading.check(" in c.source]
    assert all("passed" in "".join(o.get("text", "") for o in c.outputs) for c in checks)


def test_grade_prints_a_table_without_json(tmp_path):
    nb = _solution_with({"two_r_position": "def two_r_position(theta1, theta2, l1, l2):\n    return 0.0, 0.0\n"})
    path = tmp_path / "frank_01.ipynb"
    nbformat.write(nb, path)
    proc = subprocess.run([sys.executable, "-m", "kr5lib.grade", str(path)],
                          capture_output=True, text=True, timeout=120, env=notebook_env(tmp_path / "state"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout
    assert f"frank_01.ipynb (frank, chapter 01): {CH01_MAX - _points('01.two_r_position')} / {CH01_MAX} points" in out
    assert "01.two_r_position" in out and "not yet" in out
    assert "should be" not in out            # a graded message does not give the expected value away


# --- the rules a task's text states ----------------------------------------------------------------

_RULE = re.compile(r"(?:do\s+not\s+call|but\s+not|such\s+as|without)\s+"
                   r"((?:`[^`]+`(?:\s*,\s*|\s+or\s+|\s+and\s+)?)+)", re.I)


def _stated_rules():
    """(task id, name) for every "do not call `X`" of the exercises' texts: a rule in a chapter's
    first cell holds for all its tasks, one in a section for the tasks checked in that section."""
    found = []
    for path in sorted((ROOT / "solutions").glob("*.ipynb")):
        cells = nbformat.read(path, as_version=4).cells
        chapter = path.name[:2]
        for i, c in enumerate(cells):
            if c.cell_type != "markdown":
                continue
            names = [n for m in _RULE.finditer(c.source) for n in re.findall(r"`([^`]+)`", m.group(1))]
            if not names:
                continue
            if i == 0:
                tids = [t.id for t in core.tasks_of(chapter)]
            else:
                end = next((j for j in range(i + 1, len(cells)) if cells[j].cell_type == "markdown"
                            and cells[j].source.lstrip().startswith("## ")), len(cells))
                tids = [m for cc in cells[i:end] if cc.cell_type == "code"
                        for m in re.findall(r'grading\.check\("(\d\d\.\w+)"', cc.source)]
            for n in names:
                n = n if n.startswith("kr5lib.") else f"kr5lib.{n}"
                found += [(tid, n) for tid in tids]
    return found


RULES = _stated_rules()
OWNED_RULES = [r for r in RULES if r[0][:2] not in ("05", "10")]


def test_the_texts_state_rules_and_the_scan_finds_them():
    assert ("03.two_r_ik", "kr5lib.ik") in RULES and ("02.flange_position", "kr5lib.kuka") in RULES
    assert ("07.base_3point", "kr5lib.calibration") in RULES and ("08.ptp_fold", "kr5lib.krl") in RULES
    assert ("04.rotation_abc", "kr5lib.ik") in RULES
    assert len({tid for tid, _ in OWNED_RULES}) >= 30


def _forbidden_target(name):
    import importlib
    import types
    try:
        mod = importlib.import_module(name)
    except ImportError:
        module, _, attr = name.rpartition(".")
        return getattr(importlib.import_module(module), attr)
    if not hasattr(mod, "__path__"):
        return next(f for k, f in sorted(vars(mod).items()) if isinstance(f, types.FunctionType)
                    and f.__module__ == mod.__name__ and not k.startswith("_"))
    sub = importlib.import_module(f"{name}.emit") if name == "kr5lib.krl" else mod
    return next(f for k, f in sorted(vars(sub).items()) if isinstance(f, types.FunctionType)
                and f.__module__ == sub.__name__ and not k.startswith("_"))


@pytest.mark.parametrize("task_id, name", OWNED_RULES, ids=[f"{t}-{n}" for t, n in OWNED_RULES])
def test_each_stated_rule_is_enforced_with_a_message(task_id, name):
    t = core.lookup(task_id)
    assert any(name == f or name.startswith(f + ".") for f in t.forbid), (task_id, name, t.forbid)
    target = _forbidden_target(name)

    def answer(*args, **kwargs):
        return target(*args, **kwargs)

    r = core._run(t, answer)
    assert r.points == 0 and r.status == core.NOT_YET, r
    assert "asks you not to use" in r.message and target.__name__ in r.message, r.message


def test_the_solutions_keep_to_their_rules():
    from test_checkers import solution
    for tid in sorted({tid for tid, _ in OWNED_RULES}):
        r = core._run(core.lookup(tid), solution(tid))
        assert r.passed, (tid, r.message)


def test_a_forbidden_function_still_works_for_kr5lib_itself_and_comes_back_afterwards():
    with core.forbidding(["kr5lib.ik"]):
        assert kuka.inverse(kuka.forward(kuka.HOME)).shape[-1] == 6      # kuka.inverse calls ik: allowed
        with pytest.raises(core.Forbidden, match="kr5lib.ik"):
            ik.two_r(1.0, 1.0, 1.0, 1.0)
    assert ik.two_r(1.0, 1.0, 1.0, 1.0).shape == (2, 2)



def test_a_forbidden_function_names_the_rule_of_the_task_in_force_not_an_earlier_one():
    with core.forbidding(["kr5lib.ik"]):
        with pytest.raises(core.Forbidden, match="not to use kr5lib.ik, and"):
            ik.two_r(1.0, 1.0, 1.0, 1.0)
    with core.forbidding(["kr5lib.ik.two_r"]):
        with pytest.raises(core.Forbidden, match="not to use kr5lib.ik.two_r, and"):
            ik.two_r(1.0, 1.0, 1.0, 1.0)

# --- the student's name --------------------------------------------------------------------------

@pytest.mark.parametrize("path, how, name", [
    ("course/submitted/mo/ps03/Homework 3 - Mo.ipynb", "auto", "mo"),
    ("course/submitted/mo/ps03/03_inverse_kinematics_2r.ipynb", "auto", "mo"),
    ("in/lea_07_kinematic_simulation-Copy1.ipynb", "auto", "lea"),
    ("in/lea_07_kinematic_simulation - Copy (2).ipynb", "auto", "lea"),
    ("sam/07_kinematic_simulation - Copy.ipynb", "auto", "sam"),
    ("course/submitted/mo/ps03/lea_07_kinematic_simulation.ipynb", "file", "lea"),
    ("course/submitted/mo/ps03/lea_07_kinematic_simulation.ipynb", "folder", "ps03"),
])
def test_the_student_comes_from_nbgraders_folders_the_file_name_rule_or_the_folder(path, how, name):
    from kr5lib.grade import student_of
    assert student_of(path, "07_kinematic_simulation", how)[0] == name


def test_a_file_name_off_the_rule_is_noted():
    from kr5lib.grade import student_of
    name, notes = student_of("handed_in/Homework 3 - Mo.ipynb", "03_inverse_kinematics_2r")
    assert name == "handed_in" and "does not follow the rule" in notes[0]
