"""The exercises: generated from solutions/, solutions score full marks, exercises score zero.

Generic over every notebook in solutions/: whoever adds a chapter's exercises is held to the
same contract (first code cell imports grading, a one-line check cell after each task, summary
last, every task of kr5lib.grading.chNN checked once, at least three of them; two in the capstone).

The solution and exercise notebooks are executed once under nbval (``pytest --nbval-lax`` in a
subprocess, so that its kernels are its own) with KR5_GRADE_RESULTS set: the run proves that
they execute to the end, and the results it records give the scores.
"""
import ast
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import nbformat
import pytest

from kr5lib import exercises
from kr5lib.grading import core
from nbenv import notebook_env

ROOT = Path(__file__).resolve().parents[1]
SOLUTIONS = sorted((ROOT / "solutions").glob("*.ipynb"))
CHECK_CELL = re.compile(r'^grading\.check\("(\d\d\.[A-Za-z_][A-Za-z0-9_]*)", ([A-Za-z_][A-Za-z0-9_]*)\)$')




def chapter(path: Path) -> str:
    return path.name[:2]


def code_cells(path: Path) -> list[str]:
    nb = nbformat.read(path, as_version=4)
    return [c.source.strip() for c in nb.cells if c.cell_type == "code" and c.source.strip()]


# --- the generator ------------------------------------------------------------------------

def test_the_stub_takes_the_indentation_of_the_begin_line():
    src = "def f(x):\n    y = 1\n    ### BEGIN SOLUTION\n    return x + y\n    ### END SOLUTION\n"
    assert exercises.strip_solution(src) == 'def f(x):\n    y = 1\n    raise NotImplementedError("write your answer here")\n'


def test_every_block_of_a_cell_is_replaced():
    src = "def f():\n  ### BEGIN SOLUTION\n  return 1\n  ### END SOLUTION\n\ndef g():\n        ### BEGIN SOLUTION\n        return 2\n        ### END SOLUTION"
    out = exercises.strip_solution(src)
    assert "return" not in out and out.count("NotImplementedError") == 2
    assert '        raise NotImplementedError' in out


@pytest.mark.parametrize("src, problem", [
    ("### BEGIN SOLUTION\nx = 1\n", "line 1: ### BEGIN SOLUTION is never closed"),
    ("x = 1\n### END SOLUTION\n", "line 2: ### END SOLUTION without"),
    ("### BEGIN SOLUTION\n### BEGIN SOLUTION\n### END SOLUTION\n", "line 2: ### BEGIN SOLUTION inside the block opened on line 1"),
])
def test_markers_that_do_not_pair_up_name_the_file_cell_and_line(src, problem):
    with pytest.raises(exercises.ExerciseError, match=re.escape(f"sol.ipynb, cell 3, {problem}")):
        exercises.strip_solution(src, "sol.ipynb, cell 3")


def test_the_generator_drops_outputs_and_removes_stale_exercises(tmp_path):
    src, dst = tmp_path / "solutions", tmp_path / "exercises"
    src.mkdir()
    dst.mkdir()
    nb = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell("def f():\n    ### BEGIN SOLUTION\n    return 42\n    ### END SOLUTION",
                                  outputs=[nbformat.v4.new_output("stream", text="42")], execution_count=3),
        nbformat.v4.new_markdown_cell("Answer:\n### BEGIN SOLUTION\nforty-two\n### END SOLUTION")])
    nbformat.write(nb, src / "06_demo.ipynb")
    (dst / "08_gone.ipynb").write_text("{}")
    changed = exercises.generate(src, dst)
    assert sorted(str(Path(p).relative_to(tmp_path)) for p in changed) == [
        "exercises/06_demo.ipynb", "exercises/08_gone.ipynb", "solutions/06_demo.ipynb"]
    meta = [c.metadata["nbgrader"] for c in nbformat.read(src / "06_demo.ipynb", as_version=4).cells]
    assert meta[0]["solution"] and not meta[0]["locked"] and meta[1]["solution"]
    assert not (dst / "08_gone.ipynb").exists()
    ex = nbformat.read(dst / "06_demo.ipynb", as_version=4)
    assert ex.cells[0].outputs == [] and ex.cells[0].execution_count is None
    assert "42" not in ex.cells[0].source and "forty-two" not in ex.cells[1].source
    assert exercises.generate(src, dst) == []
    assert exercises.generate(src, dst, check=True) == []


def test_a_bad_solution_stops_the_generator_before_it_writes_anything(tmp_path):
    src, dst = tmp_path / "solutions", tmp_path / "exercises"
    src.mkdir()
    good = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1")])
    bad = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("def f():\n    ### BEGIN SOLUTION\n    return 1")])
    nbformat.write(good, src / "01_good.ipynb")
    nbformat.write(bad, src / "02_bad.ipynb")
    with pytest.raises(exercises.ExerciseError, match=r"02_bad.ipynb, cell 1, line 2"):
        exercises.generate(src, dst)
    assert not dst.exists() or not list(dst.iterdir())
    # the command, on the bad solution alone (it stops there before it needs nbgrader, 1.5 s to import)
    (src / "01_good.ipynb").unlink()
    proc = subprocess.run([sys.executable, "-m", "kr5lib.exercises", str(src), str(dst)], capture_output=True, text=True)
    assert proc.returncode == 2 and "02_bad.ipynb, cell 1, line 2" in proc.stderr
    assert not dst.exists() or not list(dst.iterdir())


def test_the_command_line_check_fails_when_an_exercise_is_out_of_date(tmp_path, capsys):
    # the command's main() in this process (the test above runs `python -m kr5lib.exercises` itself;
    # each such start imports nbgrader, 2-3 s)
    src = tmp_path / "solutions"
    src.mkdir()
    nbformat.write(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1")]), src / "06_demo.ipynb")
    argv = [str(src), str(tmp_path / "exercises")]
    assert exercises.main(argv + ["--check"]) == 1
    assert "out of date: " in capsys.readouterr().out and not (tmp_path / "exercises").exists()
    assert exercises.main(argv) == 0
    assert exercises.main(argv + ["--check"]) == 0
    assert capsys.readouterr().out.splitlines()[-1].endswith("exercises: up to date")


def test_regenerating_the_exercises_changes_nothing():
    stale = exercises.generate(ROOT / "solutions", ROOT / "exercises", check=True)
    assert stale == [], f"run `python -m kr5lib.exercises solutions exercises`: out of date: {stale}"


# --- the contract every solution notebook keeps ----------------------------------------------

@pytest.mark.parametrize("path", SOLUTIONS, ids=lambda p: p.name)
def test_a_solution_notebook_keeps_the_exercise_contract(path):
    cells = code_cells(path)
    assert re.search(r"^from kr5lib import grading\b", cells[0], re.M), \
        f"{path.name}: the first code cell should import grading, it is:\n{cells[0]}"
    assert cells[-1] == "grading.summary()", f"{path.name}: the last code cell should be grading.summary()"
    checked = {}
    for i, src in enumerate(cells):
        if "grading.check(" in src:
            m = CHECK_CELL.match(src)
            assert m, f"{path.name}: a check cell is one line grading.check(\"NN.name\", function), not:\n{src}"
            task_id, name = m.groups()
            assert task_id not in checked, f"{path.name}: {task_id} is checked twice"
            assert task_id.startswith(chapter(path) + "."), f"{path.name}: {task_id} belongs to another chapter"
            defs = [n.name for c in cells[:i] for n in ast.parse(c).body if isinstance(n, ast.FunctionDef)]
            assert name in defs, f"{path.name}: {task_id} checks {name}, which no cell above defines"
            answer_cell = next(c for c in reversed(cells[:i]) if re.search(rf"^def {name}\(", c, re.M))
            assert exercises.BEGIN in answer_cell, f"{path.name}: {name} has no {exercises.BEGIN} block"
            checked[task_id] = name
    tasks = [t.id for t in core.tasks_of(chapter(path))]
    fewest = 2 if chapter(path) == "11" else 3      # the capstone's open-ended program is worth several
    assert len(tasks) >= fewest, f"chapter {chapter(path)} has {len(tasks)} graded tasks, fewer than {fewest}"
    assert sorted(checked) == sorted(tasks), f"{path.name} checks {sorted(checked)}, the chapter has {sorted(tasks)}"


def test_every_chapter_between_the_introduction_and_the_capstone_has_a_solution_notebook():
    chapters = {chapter(p) for p in SOLUTIONS}
    taught = sorted(p.name[:2] for p in (ROOT / "notebooks").glob("*.ipynb"))[1:-1]
    missing = [n for n in taught if n not in chapters]
    assert not missing, f"chapters without a solution notebook: {missing}"


# --- executed: solutions score full marks, exercises score zero ----------------------------

@pytest.fixture(scope="module")
def nbval_run():
    """Run nbval over solutions/ and exercises/ once; (returncode, output, results by folder)."""
    tmp = Path(tempfile.mkdtemp(prefix="kr5-exercises-"))
    results = tmp / "results.jsonl"
    env = notebook_env(tmp)
    env[core.RESULTS_ENV] = str(results)
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "--nbval-lax", "-q", "-p", "no:cacheprovider", "-o", "addopts=",
         "--nbval-cell-timeout=60", "solutions", "exercises"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    by_folder = {}
    if results.exists():
        for line in results.read_text().splitlines():
            r = json.loads(line)
            by_folder.setdefault(Path(r["cwd"]).name, {})[r["task"]] = r
    yield proc.returncode, proc.stdout + proc.stderr, by_folder
    shutil.rmtree(tmp, ignore_errors=True)


@pytest.mark.notebooks
def test_solutions_and_exercises_run_to_the_end_under_nbval(nbval_run):
    rc, out, _ = nbval_run
    assert rc == 0, out[-4000:]


@pytest.mark.notebooks
@pytest.mark.parametrize("path", SOLUTIONS, ids=lambda p: p.name)
def test_every_solution_scores_full_marks(path, nbval_run):
    recorded = nbval_run[2].get("solutions", {})
    score, maximum, rows = core.tally(recorded, core.tasks_of(chapter(path)))
    assert score == maximum > 0, "\n".join(r.line() for r in rows if not r.passed)


@pytest.mark.notebooks
@pytest.mark.parametrize("path", SOLUTIONS, ids=lambda p: p.name)
def test_every_shipped_exercise_scores_zero(path, nbval_run):
    recorded = nbval_run[2].get("exercises", {})
    score, maximum, rows = core.tally(recorded, core.tasks_of(chapter(path)))
    assert maximum > 0 and score == 0
    assert all(r.status == core.NOT_ATTEMPTED for r in rows), "\n".join(r.line() for r in rows)


# --- a deliberately wrong answer loses marks ---------------------------------------------------

WRONG = '''
import numpy as _np
def _deliberately_wrong(f):
    """f with every number it returns off by 0.37 (strings get a stray character, bools flip)."""
    def off(v):
        if isinstance(v, (bool, _np.bool_)):
            return not v
        if isinstance(v, str):
            return v + "?"
        if isinstance(v, dict):
            return {k: off(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return type(v)(off(x) for x in v)
        try:
            return _np.asarray(v, dtype=float) + 0.37
        except (TypeError, ValueError):
            return None
    def wrong(*args, **kwargs):
        return off(f(*args, **kwargs))
    return wrong
'''


def wrong_answer_notebook(path: Path, out: Path) -> None:
    """A copy of a solution whose every answer is wrapped to come back slightly wrong."""
    nb = nbformat.read(path, as_version=4)
    cells = []
    for cell in nb.cells:
        cells.append(cell)
        if cell.cell_type == "code" and exercises.BEGIN in cell.source:
            names = [n.name for n in ast.parse(cell.source).body if isinstance(n, ast.FunctionDef)]
            cells.append(nbformat.v4.new_code_cell("\n".join(f"{n} = _deliberately_wrong({n})" for n in names)))
    first_code = next(i for i, c in enumerate(cells) if c.cell_type == "code")
    cells.insert(first_code + 1, nbformat.v4.new_code_cell(WRONG))
    nb.cells = cells
    nbformat.write(nb, out)


@pytest.mark.notebooks
def test_a_solution_with_deliberately_wrong_answers_loses_every_task(tmp_path):
    handed_in = tmp_path / "handed_in"
    handed_in.mkdir()
    for p in SOLUTIONS:
        wrong_answer_notebook(p, handed_in / p.name)
    proc = subprocess.run(
        [sys.executable, "-m", "kr5lib.grade", "--json", *sorted(map(str, handed_in.glob("*.ipynb")))],
        cwd=tmp_path, env=notebook_env(tmp_path / "state"), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    reports = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(reports) == len(SOLUTIONS)
    for r in reports:
        assert r["reason"] is None, f"{r['notebook']}: {r['reason']}"
        passed = [t["task"] for t in r["tasks"] if t["status"] == core.PASSED]
        assert r["max"] > 0 and not passed, f"{r['notebook']}: these tasks accept a wrong answer: {passed}"
        assert all(t["status"] == core.NOT_YET for t in r["tasks"]), r["tasks"]


@pytest.mark.parametrize("path", SOLUTIONS, ids=lambda p: p.name)
def test_a_solution_carries_nbgrader_metadata_with_the_tasks_points(path):
    cells = nbformat.read(path, as_version=4).cells
    meta = [c.metadata.get("nbgrader") for c in cells]
    assert all(m and m["schema_version"] == 3 for m in meta), f"{path.name}: run python -m kr5lib.exercises"
    ids = [m["grade_id"] for m in meta]
    assert len(set(ids)) == len(ids), f"{path.name}: grade_ids repeat"
    points = {}
    for c, m in zip(cells, meta):
        found = CHECK_CELL.match(c.source.strip()) if c.cell_type == "code" else None
        assert m["solution"] == (exercises.BEGIN in c.source) and m["locked"] == (not m["solution"])
        assert m["grade"] == bool(found), c.source
        if found:
            points[found.group(1)] = m["points"]
    assert points == {t.id: t.points for t in core.tasks_of(chapter(path))}
