"""The course notebooks: they run under nbval, are committed without outputs, leave no process behind.

nbval (``pytest --nbval-lax``) runs in a subprocess so that its kernels are its own; the
notebooks carry assertions where a result matters, so "lax" still fails on a wrong result.
KR5_FAST=1 shortens the few long loops. The solution and exercise notebooks are executed
under nbval by tests/test_exercises.py.
"""
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import nbformat
import psutil
import pytest
from nbenv import notebook_env

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK_DIRS = ("notebooks", "solutions", "exercises")
ALL_NOTEBOOKS = sorted(p for d in NOTEBOOK_DIRS for p in (ROOT / d).glob("*.ipynb"))
MARK = "KR5_TEST_RUN"




def processes_marked(mark: str) -> list:
    """The processes still alive whose environment carries MARK=mark (ours, started by the run)."""
    found = []
    for p in psutil.process_iter(["pid"]):
        try:
            if p.environ().get(MARK) == mark:
                found.append(p)
        except (psutil.Error, OSError):
            continue
    return found


@pytest.fixture(scope="module")
def nbval_course():
    """nbval over notebooks/ in a subprocess; (returncode, output, seconds, processes left)."""
    with tempfile.TemporaryDirectory(prefix="kr5-notebooks-") as tmp:
        mark = uuid.uuid4().hex
        env = notebook_env(Path(tmp))
        env[MARK] = mark
        t0 = time.monotonic()
        proc = subprocess.run(
            [sys.executable, "-m", "pytest", "--nbval-lax", "-q", "-p", "no:cacheprovider", "-o", "addopts=",
             "--nbval-cell-timeout=120", "--durations=0", "notebooks"],
            cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
        seconds = time.monotonic() - t0
        deadline = time.monotonic() + 5.0
        left = processes_marked(mark)
        while left and time.monotonic() < deadline:
            time.sleep(0.25)
            left = processes_marked(mark)
        described = [f"{p.pid}: {' '.join(p.cmdline())[:200]}" for p in left if p.is_running()]
        for p in left:                       # started by this run: do not leave them behind
            try:
                p.kill()
            except psutil.Error:
                pass
        yield proc.returncode, proc.stdout + proc.stderr, seconds, described


@pytest.mark.notebooks
def test_every_course_notebook_runs_under_nbval(nbval_course):
    rc, out, seconds, _ = nbval_course
    print(f"nbval over notebooks/: {seconds:.1f} s")
    assert (ROOT / "notebooks" / "00_introduction.ipynb").exists()
    assert rc == 0, out[-6000:]


@pytest.mark.notebooks
def test_no_process_outlives_the_notebook_kernels(nbval_course):
    assert nbval_course[3] == [], f"left running after nbval: {nbval_course[3]}"


@pytest.mark.parametrize("path", ALL_NOTEBOOKS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_a_committed_notebook_carries_no_outputs(path):
    nb = nbformat.read(path, as_version=4)
    dirty = [i for i, c in enumerate(nb.cells, 1)
             if c.cell_type == "code" and (c.get("outputs") or c.get("execution_count") is not None)]
    assert not dirty, f"{path.relative_to(ROOT)}: cells {dirty} carry outputs; clear them before committing"


@pytest.mark.parametrize("path", ALL_NOTEBOOKS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_a_notebook_is_valid_and_runs_in_the_python3_kernel(path):
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    assert nb.metadata.get("kernelspec", {}).get("name") == "python3"
