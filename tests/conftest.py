"""What the test modules share within one run: each chapter of notebooks/ executed once, under nbval.

``chapter_run(name)`` runs ``pytest --nbval-lax notebooks/NAME.ipynb`` in a subprocess (its kernel is
its own, in the tests' short mode KR5_FAST, with a private temp directory) and keeps what came of it
in a folder shared by the xdist workers: nbval's result, the processes the run left alive, what it
left in its temp directory, and the notebook with the outputs nbval received (tests/nbenv.py writes
it). A file lock per chapter has the first test that asks run it; every other test of the run, on
either worker, reads the same result. tests/test_notebooks.py holds nbval's result, the page checks
(tests/test_every_view.py, tests/test_site.py) export the executed notebook as the site does.

The slow end-to-end tests are collected first, the longest first, so that with two workers
neither ends the run alone on a long test.
"""
import fcntl
import json
import os
import subprocess
import sys
import time
import uuid
from pathlib import Path

import psutil
import pytest

from nbenv import EXECUTED_ENV, measure_figures, notebook_env

ROOT = Path(__file__).resolve().parents[1]
CHAPTERS = sorted(p.stem for p in (ROOT / "notebooks").glob("*.ipynb"))
MARK = "KR5_TEST_RUN"
_INLINE_BACKEND = "module://matplotlib_inline.backend_inline"     # plots as images, as the site shows them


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


def _settle(look, seconds=5.0):
    """look() until it finds nothing or the time is up; what it last found."""
    deadline = time.monotonic() + seconds
    found = look()
    while found and time.monotonic() < deadline:
        time.sleep(0.25)
        found = look()
    return found


def _nbval_chapter(name: str, folder: Path) -> dict:
    """nbval over one chapter in a subprocess; the executed notebook lands in folder/NAME.ipynb, what its
    kernel measured of each figure in the file named by "figures" (tests/nbenv.py, measure_figures)."""
    state = folder / f"{name}.state"
    private_tmp = state / "tmp"
    private_tmp.mkdir(parents=True, exist_ok=True)
    mark = uuid.uuid4().hex
    env = notebook_env(state)
    env.update({MARK: mark, EXECUTED_ENV: str(folder), "MPLBACKEND": _INLINE_BACKEND,
                "PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1",     # nbval and the keeper only: a quicker start
                "TMPDIR": str(private_tmp), "TEMP": str(private_tmp), "TMP": str(private_tmp),
                "PYTHONPATH": os.pathsep.join([str(ROOT / "tests"), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)})
    figures = state / "figures.jsonl"
    measure_figures(env, figures)
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-p", "nbval", "-p", "nbenv", "--nbval-lax", "-q", "-p", "no:cacheprovider",
         "-o", "addopts=", "--nbval-cell-timeout=120", f"notebooks/{name}.ipynb"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    seconds = time.monotonic() - t0
    left = _settle(lambda: processes_marked(mark))
    described = [f"{p.pid}: {' '.join(p.cmdline())[:200]}" for p in left if p.is_running()]
    for p in left:                                  # started by this run: do not leave them behind
        try:
            p.kill()
        except psutil.Error:
            pass
    # a folder's watcher takes up to 0.1 s to remove what it watched
    temp_left = _settle(lambda: sorted(p.name for p in private_tmp.iterdir()))
    executed = folder / f"{name}.ipynb"
    return {"returncode": proc.returncode, "output": proc.stdout + proc.stderr, "seconds": seconds,
            "processes_left": described, "temp_left": temp_left,
            "notebook": str(executed) if executed.is_file() else None, "figures": str(figures)}


@pytest.fixture(scope="session")
def run_folder(tmp_path_factory) -> Path:
    """A folder of this run that both xdist workers see (the parent of their own base temp folders)."""
    base = tmp_path_factory.getbasetemp()
    shared = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "shared"
    shared.mkdir(exist_ok=True)
    return shared


@pytest.fixture(scope="session")
def chapter_run(run_folder):
    """chapter_run(name) -> the dict of _nbval_chapter for notebooks/NAME.ipynb, run once per test run."""
    folder = run_folder / "chapters"
    folder.mkdir(exist_ok=True)

    def get(name: str) -> dict:
        assert name in CHAPTERS, f"no chapter {name} in notebooks/"
        done = folder / f"{name}.json"
        with open(folder / f"{name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)        # the other worker waits here while this one runs it
            try:
                if not done.is_file():
                    result = _nbval_chapter(name, folder)
                    done.with_suffix(".part").write_text(json.dumps(result))
                    done.with_suffix(".part").replace(done)
                return json.loads(done.read_text())
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    return get


def executed_notebook(result: dict):
    """The notebook nbval executed, read back; fails the test when nbval did not run it whole."""
    import nbformat

    assert result["returncode"] == 0 and result["notebook"], result["output"][-4000:]
    return nbformat.read(result["notebook"], as_version=4)


# The tests that take the longest, the longest first (as measured with --durations on two workers: a
# module of shared set-up counts whole); then the rest in the order they are collected. With two
# workers, each long test starts early on one of them.
_VIEWS = "tests/test_every_view.py::test_every_3d_output_of_the_chapter_draws_and_every_formula_is_typeset"
LONG_FIRST = (
    "tests/test_lab.py::",              # its first test, the lab run, is the longest of the suite
    "tests/test_exercises.py::",
    "tests/test_hub.py::",
    f"{_VIEWS}[11_capstone]",
    "tests/test_grade_attacks.py::",
    f"{_VIEWS}[07_kinematic_simulation]",
    "tests/test_nbgrader.py::",
    "tests/test_notebooks.py::test_the_chapter_runs_under_nbval",
    "tests/test_every_view.py::",
    "tests/test_grading.py::",
    "tests/test_viz.py::",
    "tests/test_chapter_text.py::",
    "tests/test_project.py::",
    "tests/test_viz_cell.py::",
    "tests/test_doctests.py::",
    "tests/test_site.py::",
)


def pytest_collection_modifyitems(items):
    def rank(item):
        for k, prefix in enumerate(LONG_FIRST):
            if item.nodeid.startswith(prefix):
                return k
        return len(LONG_FIRST)

    items[:] = sorted(items, key=rank)          # stable: within a rank the collected order stays



# Two workers share the run as units: a module is one unit (its module-scoped fixtures -- a JupyterLab,
# a hub, a site build, nbval over the exercises -- are set up once, on one worker), except the tests
# below, each a unit of its own so that both workers take them; the units go to whichever worker is
# free, in the order above (xdist's own order would put the modules with the most tests first).
SEPARATE = ("tests/test_notebooks.py::", "tests/test_every_view.py::")


@pytest.hookimpl(optionalhook=True)          # a hook of xdist's: a run without xdist (-p no:xdist) has none
def pytest_xdist_make_scheduler(config, log):
    from xdist.scheduler import LoadScopeScheduling

    class LongFirst(LoadScopeScheduling):
        def _split_scope(self, nodeid):
            return nodeid if nodeid.startswith(SEPARATE) else nodeid.split("::", 1)[0]

    config.option.loadscopereorder = False
    return LongFirst(config, log)
