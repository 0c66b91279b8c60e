"""Exercise notebooks generated from their solutions: ``python -m kr5lib.exercises SOLUTIONS EXERCISES``.

A solution notebook (``solutions/NN_name.ipynb``) is the single source of an exercise. Every
answer sits between two marker lines inside the function the student writes::

    def wrist_centre(pose_mm):
        ### BEGIN SOLUTION
        ...
        ### END SOLUTION

The generator replaces the markers and everything between them with
``raise NotImplementedError("write your answer here")`` at the indentation of the BEGIN line,
drops every output, records the chapter NN in the notebook's metadata (``metadata.kr5.chapter``)
and writes ``EXERCISES/NN_name.ipynb``. In a markdown cell the block
becomes ``*Your answer here.*``. ``--check`` writes nothing and fails when a file would change
(the committed exercises must be exactly what the solutions generate).

The same run keeps solutions/ an nbgrader source and makes exercises/ what nbgrader releases from
it. :func:`nbgrader_metadata` gives every cell of a solution nbgrader's metadata (schema 3) and the
solution is rewritten when it lacks it: a cell with a BEGIN SOLUTION block is a solution cell; a check
cell ``grading.check("NN.task", f)`` is an autograded test cell worth the task's points, locked; every
other cell is locked. An exercise is that solution as nbgrader's ``generate_assignment`` releases it:
the answers replaced by the stub above (the course's nbgrader configuration, :func:`nbgrader_settings`,
gives nbgrader the same stubs), the locked and test cells marked undeletable and uneditable, and every
nbgrader cell carrying the checksum nbgrader computes (:func:`nbgrader.utils.compute_checksum`). So a
student who is handed an exercise and submits it through nbgrader's exchange is autograded against the
same cells (tests/test_nbgrader.py runs generate_assignment and compares). Under ``autograde`` a check
cell raises when its task fails (:data:`kr5lib.grading.core.NBGRADER_ENV`).

>>> print(strip_solution('''def f(x):
...     ### BEGIN SOLUTION
...     return 2 * x
...     ### END SOLUTION'''))
def f(x):
    raise NotImplementedError("write your answer here")
"""
from __future__ import annotations

import argparse
import copy
import re
import sys
from pathlib import Path

import nbformat

__all__ = ["ExerciseError", "strip_solution", "make_exercise", "grade_id", "nbgrader_metadata", "nbgrader_settings",
           "generate",
           "BEGIN", "END", "STUB", "MARKDOWN_STUB"]

BEGIN = "### BEGIN SOLUTION"
END = "### END SOLUTION"
STUB = 'raise NotImplementedError("write your answer here")'
MARKDOWN_STUB = "*Your answer here.*"
_CHECK = re.compile(r'^grading\.check\("(\d\d\.[A-Za-z_][A-Za-z0-9_]*)", [A-Za-z_][A-Za-z0-9_]*\)$')


class ExerciseError(ValueError):
    """A solution notebook whose markers do not pair up; the message names file, cell and line."""


def strip_solution(source: str, where: str = "<cell>", stub: str = STUB) -> str:
    """The source with every BEGIN/END SOLUTION block replaced by ``stub`` (same indentation).

    ``where`` names the cell in error messages (``solutions/01_dh.ipynb, cell 4``).

    >>> strip_solution("x = 1")
    'x = 1'
    """
    out, indent, begin_line = [], None, None
    for n, line in enumerate(source.split("\n"), start=1):
        marker = line.strip()
        if marker == BEGIN:
            if indent is not None:
                raise ExerciseError(f"{where}, line {n}: {BEGIN} inside the block opened on line {begin_line}")
            indent, begin_line = line[: len(line) - len(line.lstrip())], n
        elif marker == END:
            if indent is None:
                raise ExerciseError(f"{where}, line {n}: {END} without a {BEGIN} before it")
            out.append(indent + stub)
            indent = None
        elif indent is None:
            out.append(line)
    if indent is not None:
        raise ExerciseError(f"{where}, line {begin_line}: {BEGIN} is never closed by {END}")
    return "\n".join(out)


def grade_id(task_id: str) -> str:
    """nbgrader's grade_id of the check cell of task ``task_id``.

    >>> grade_id("01.dh_transform")
    'check_01_dh_transform'
    """
    return "check_" + task_id.replace(".", "_")


def nbgrader_metadata(nb, where: str = "<notebook>"):
    """A copy of the solution ``nb`` whose every cell carries nbgrader's metadata (schema version 3).

    Solution cells (a BEGIN SOLUTION block, code only) are ``solution: true``; check cells are
    autograded tests worth their task's points, locked; all other cells are locked. grade_ids
    are the task id or the cell's id, so they stay the same from one run to the next.

    >>> import nbformat
    >>> nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell('grading.check("01.dh_transform", f)')])
    >>> meta = nbgrader_metadata(nb).cells[0].metadata["nbgrader"]
    >>> meta["grade"], meta["points"], meta["locked"], meta["grade_id"]
    (True, 2, True, 'check_01_dh_transform')
    """
    from kr5lib.grading import core

    out = copy.deepcopy(nb)
    for i, cell in enumerate(out.cells, start=1):
        meta = {"grade": False, "locked": True, "schema_version": 3, "solution": False, "task": False,
                "grade_id": f"cell_{cell.get('id') or i}"}
        source = cell.source.strip()
        m = _CHECK.match(source) if cell.cell_type == "code" else None
        if BEGIN in cell.source:
            meta.update(solution=True, locked=False, grade_id=f"answer_{cell.get('id') or i}")
            if cell.cell_type != "code":        # nbgrader grades a written answer by hand
                meta.update(grade=True, points=0)
        elif m:
            try:
                points = core.lookup(m.group(1)).points
            except KeyError as e:
                raise ExerciseError(f"{where}, cell {i}: {e.args[0]}") from None
            meta.update(grade=True, points=points, grade_id=grade_id(m.group(1)))
        cell.metadata["nbgrader"] = meta
    return out


def make_exercise(nb, where: str = "<notebook>"):
    """A copy of the solution ``nb`` as nbgrader releases it: answers stubbed out, no outputs,
    locked cells undeletable and uneditable, nbgrader's checksums (``nb`` carries nbgrader's
    metadata, :func:`nbgrader_metadata`; a cell without it is left unmarked)."""
    ex = copy.deepcopy(nb)
    for i, cell in enumerate(ex.cells, start=1):
        if cell.cell_type == "code":
            cell.source = strip_solution(cell.source, f"{where}, cell {i}")
            cell.outputs = []
            cell.execution_count = None
        elif cell.cell_type == "markdown":
            cell.source = strip_solution(cell.source, f"{where}, cell {i}", stub=MARKDOWN_STUB)
        meta = cell.metadata.get("nbgrader")
        if not meta:
            continue
        # as nbgrader's LockCells: an answer cell cannot be deleted, a test or locked cell neither be
        # deleted nor edited
        cell.metadata["deletable"] = False
        if not meta.get("solution"):
            cell.metadata["editable"] = False
        # nbgrader's own rule, so that its autograde agrees (imported here, at its first use: the
        # import takes 1.5 s of CPU, which a solution stopped on a bad block never needs)
        from nbgrader.utils import compute_checksum
        meta["checksum"] = compute_checksum(cell)
        meta["cell_type"] = cell.cell_type
    return ex


def nbgrader_settings(c, sandbox: bool = True) -> None:
    """Put the course's nbgrader settings into the traitlets config ``c`` (an nbgrader_config.py
    calls it with its ``get_config()``).

    generate_assignment writes this module's stubs, so that a release is the exercise; kernels talk
    to nbgrader over encrypted sockets (no "running over TCP without encryption" warning per
    notebook); each notebook of a submission may take two minutes per cell. With ``sandbox``
    (the default) autograde runs every student's kernel in the grade command's sandbox
    (:mod:`kr5lib.sandbox`): its Execute preprocessor is :class:`kr5lib.grade.SandboxedExecute`,
    whose kernels start through :class:`kr5lib.grade.SandboxedKernelManager` (nbgrader's own
    ``Execute.kernel_manager_class`` cannot be set from a config: Execute overrides it). Where the
    sandbox cannot be made, autograde then refuses each notebook with a message naming what is missing.

    >>> from traitlets.config import Config
    >>> c = Config(); nbgrader_settings(c); c.ClearSolutions.code_stub["python"] == STUB
    True
    """
    c.ClearSolutions.code_stub = {"python": STUB}
    c.ClearSolutions.text_stub = MARKDOWN_STUB
    c.KernelManager.transport_encryption = "auto"
    c.ExecutePreprocessor.timeout = 120
    if sandbox:
        from nbgrader.converters.autograde import Autograde
        from nbgrader.preprocessors import Execute
        c.Autograde.autograde_preprocessors = [
            "kr5lib.grade.SandboxedExecute" if pp is Execute else pp
            for pp in Autograde.class_traits()["autograde_preprocessors"].default()]


def _text(nb) -> str:
    s = nbformat.writes(nb)
    return s if s.endswith("\n") else s + "\n"


def generate(solutions_dir, exercises_dir, check: bool = False) -> list[str]:
    """Write an exercise for every ``*.ipynb`` of ``solutions_dir`` into ``exercises_dir``.

    Notebooks in ``exercises_dir`` without a solution are removed; a solution without its
    nbgrader metadata (:func:`nbgrader_metadata`) is rewritten with it. Returns the paths that
    changed (with ``check=True``: that would change; nothing is written).
    """
    src, dst = Path(solutions_dir), Path(exercises_dir)
    if not src.is_dir():
        raise ExerciseError(f"{src}: no such folder of solution notebooks")
    # Every exercise is made in memory first: a bad solution stops the run before anything is written.
    texts, sources = {}, {}
    for path in sorted(src.glob("*.ipynb")):
        try:
            nb = nbformat.read(path, as_version=4)
        except Exception as e:
            raise ExerciseError(f"{path}: not a readable notebook ({type(e).__name__}: {e})") from None
        if path.name[:2].isdigit():
            # the grade command reads the chapter from here, not from a file name a student may change;
            # in the solution too, so that nbgrader's release carries it
            nb.metadata.setdefault("kr5", {})["chapter"] = path.name[:2]
        source = nbgrader_metadata(nb, str(path))
        texts[path.name] = _text(make_exercise(source, str(path)))
        sources[path] = _text(source)
    changed = []
    for path, text in sources.items():
        if path.read_text(encoding="utf-8") != text:
            changed.append(str(path))
            if not check:
                tmp = path.with_name(f".{path.name}.tmp")
                tmp.write_text(text, encoding="utf-8")
                tmp.replace(path)
    wanted = set(texts)
    for name, text in texts.items():
        target = dst / name
        if not target.exists() or target.read_text(encoding="utf-8") != text:
            changed.append(str(target))
            if not check:
                dst.mkdir(parents=True, exist_ok=True)
                tmp = target.with_name(f".{name}.tmp")
                tmp.write_text(text, encoding="utf-8")
                tmp.replace(target)
    if dst.is_dir():
        for stale in sorted(dst.glob("*.ipynb")):
            if stale.name not in wanted:
                changed.append(str(stale))
                if not check:
                    stale.unlink()
    return changed


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m kr5lib.exercises", description=__doc__.split("\n")[0].replace("``", ""))
    p.add_argument("solutions", help="folder of solution notebooks (the source)")
    p.add_argument("exercises", help="folder to write the exercise notebooks into")
    p.add_argument("--check", action="store_true", help="write nothing; exit 1 if any exercise is out of date")
    args = p.parse_args(argv)
    try:
        changed = generate(args.solutions, args.exercises, check=args.check)
    except ExerciseError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    verb = "out of date" if args.check else "written"
    for c in changed:
        print(f"{verb}: {c}")
    if not changed:
        print(f"{args.exercises}: up to date")
    return 1 if (args.check and changed) else 0


if __name__ == "__main__":
    sys.exit(main())
