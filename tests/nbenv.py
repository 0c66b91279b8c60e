"""The environment in which the tests run notebooks: Jupyter, IPython and matplotlib state in a temp folder."""
import json
import os
import shlex
import sys
from pathlib import Path

from kr5lib.grading.core import GRADING_ENV, RESULTS_ENV


_font_list = []


def matplotlib_font_list() -> tuple:
    """(file name, text) of matplotlib's font cache, built once per process from the fonts installed.

    Each run's MPLCONFIGDIR is its own and starts empty, so each would scan the fonts and write this
    list again (0.2-0.4 s of every kernel); notebook_env puts a copy in it instead. matplotlib reads it
    as the cache it wrote itself (it checks the version in its name and inside)."""
    if not _font_list:
        import tempfile

        from matplotlib import font_manager

        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / f"fontlist-v{font_manager.FontManager.__version__}.json"
            font_manager.json_dump(font_manager.FontManager(), path)
            _font_list.append((path.name, path.read_text(encoding="utf-8")))
    return _font_list[0]


def notebook_env(tmp: Path) -> dict:
    """os.environ plus Agg plots, the short test mode (KR5_FAST) and every config dir inside ``tmp``
    (matplotlib's with the font cache in place), with Python's byte code written and read again."""
    env = dict(os.environ, MPLBACKEND="Agg", KR5_FAST="1", PYDEVD_DISABLE_FILE_VALIDATION="1")
    for var, sub in (("JUPYTER_CONFIG_DIR", "jupyter/config"), ("JUPYTER_DATA_DIR", "jupyter/data"),
                     ("JUPYTER_RUNTIME_DIR", "jupyter/runtime"), ("IPYTHONDIR", "ipython"),
                     ("MPLCONFIGDIR", "matplotlib")):
        env[var] = str(Path(tmp) / sub)
        Path(env[var]).mkdir(parents=True, exist_ok=True)
    name, text = matplotlib_font_list()
    (Path(env["MPLCONFIGDIR"]) / name).write_text(text, encoding="utf-8")
    # Where the environment forbids byte code (PYTHONDONTWRITEBYTECODE), every kernel and subprocess
    # would compile kr5lib and tests/ anew (about 0.1 s each): their __pycache__ is git-ignored and not
    # copied into the course or the graders' projects.
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.pop(RESULTS_ENV, None)        # a notebook run by a test writes into no outer results file
    env.pop(GRADING_ENV, None)        # and checks itself, as in the student's own kernel
    return env


#: The grade command as the tests call it. KR5_GRADE_ARGS adds options to every such run from this
#: one place (e.g. ``--unsafe`` where a machine has no user namespaces for the sandbox).
GRADE_COMMAND = [sys.executable, "-m", "kr5lib.grade", *shlex.split(os.environ.get("KR5_GRADE_ARGS", ""))]


# --- nbval's run kept: `pytest -p nbenv --nbval-lax ...` with KR5_EXECUTED_DIR set writes each notebook,
# with the outputs nbval received for its cells, to KR5_EXECUTED_DIR/NAME.ipynb (tests/conftest.py
# runs each chapter so once per test run, and the page checks export what it wrote).
EXECUTED_ENV = "KR5_EXECUTED_DIR"
_ran = {}


def pytest_runtest_makereport(item, call):
    """After a notebook cell ran under nbval: its outputs and execution count into the notebook nbval read."""
    if call.when != "call" or not hasattr(item, "test_outputs") or not hasattr(item.parent, "nb"):
        return None
    count = _ran.setdefault(item.parent, [0])
    if item.test_outputs is not None:            # None: the cell was skipped, not run
        count[0] += 1
        item.cell.outputs = list(item.test_outputs)
        item.cell.execution_count = count[0]
    return None


def pytest_sessionfinish(session):
    import nbformat

    folder = os.environ.get(EXECUTED_ENV)
    if not folder:
        return
    for nb_file in _ran:
        target = Path(folder) / Path(str(nb_file.fspath)).name
        part = target.with_suffix(".part")
        nbformat.write(nb_file.nb, part)
        part.replace(target)


# --- every figure measured as the kernel draws it -----------------------------------------------------
# In the chapter runs (tests/conftest.py) an IPython start-up file in the run's own IPYTHONDIR wraps
# matplotlib's print_figure: for each PNG the inline backend writes it appends one JSON line (the cell's
# ordinal among the cells the kernel ran, that cell's source, the PNG's width and dpi, the smallest font
# size drawn and the three smallest texts) to a file of the run. It leaves no name in the user's
# namespace and prints nothing, so the outputs nbval compares are those of a plain kernel.
# tests/test_chapter_text.py reads the lines back (figures_drawn) and applies the notebook-width rule.
_MEASURE = r'''
def _kr5_measure_figures(out_file):
    import io, json, struct
    import matplotlib.backend_bases as bb
    import matplotlib.text as mt
    from IPython import get_ipython

    ran = {"ordinal": 0, "source": None}

    def pre_run_cell(info):
        ran["ordinal"] += 1
        ran["source"] = info.raw_cell

    get_ipython().events.register("pre_run_cell", pre_run_cell)
    print_figure = bb.FigureCanvasBase.print_figure

    def measured(self, filename, *args, **kwargs):
        out = print_figure(self, filename, *args, **kwargs)
        if isinstance(filename, io.BytesIO) and (kwargs.get("format") or "") == "png":
            width = struct.unpack(">I", filename.getvalue()[16:20])[0]
            dpi = kwargs.get("dpi") or self.figure.dpi
            dpi = self.figure.dpi if dpi == "figure" else dpi
            drawn = [t for t in self.figure.findobj(mt.Text) if t.get_visible() and t.get_text().strip()]
            sizes = [t.get_fontsize() for t in drawn if t.get_figure() is not None]
            texts = sorted((t.get_fontsize(), t.get_text().strip()[:30]) for t in drawn)[:3]
            with open(out_file, "a", encoding="utf-8") as f:
                f.write(json.dumps({"ordinal": ran["ordinal"], "source": ran["source"], "width": width,
                                    "dpi": float(dpi), "size_pt": min(sizes) if sizes else None,
                                    "texts": texts}) + "\n")
        return out

    bb.FigureCanvasBase.print_figure = measured


_kr5_measure_figures(%r)
del _kr5_measure_figures
'''


def measure_figures(env: dict, out_file: Path) -> None:
    """Kernels started with ``env`` (from notebook_env) record every figure they draw into out_file."""
    startup = Path(env["IPYTHONDIR"]) / "profile_default" / "startup"
    startup.mkdir(parents=True, exist_ok=True)
    (startup / "00-kr5-measure-figures.py").write_text(_MEASURE % str(out_file), encoding="utf-8")
    Path(out_file).write_text("", encoding="utf-8")


def figures_drawn(out_file: Path, executed) -> list:
    """(code cell number, PNG width, dpi, smallest font size in pt, smallest texts) of every figure that
    the measured run recorded in out_file; ``executed`` is the notebook that run wrote (its code cells
    numbered from 1 in the notebook's order, as nbval shows them)."""
    code = [c for c in executed.cells if c.cell_type == "code"]
    # the kernel counts the cells it ran; IPython runs no blank one (it returns before its events)
    ran = sorted((c.execution_count, k) for k, c in enumerate(code, start=1)
                 if c.execution_count is not None and c.source.strip())
    figures = []
    for line in Path(out_file).read_text(encoding="utf-8").splitlines():
        item = json.loads(line)
        number = ran[item["ordinal"] - 1][1] if 0 < item["ordinal"] <= len(ran) else None
        if number is None or code[number - 1].source != item["source"]:
            raise AssertionError(f"{out_file}: a figure drawn by a cell the notebook does not hold: "
                                 f"{(item['source'] or '')[:200]!r}")
        figures.append((number, item["width"], item["dpi"], item["size_pt"], item["texts"]))
    return figures
