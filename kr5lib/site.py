"""A static site of the executed course: ``python -m kr5lib.site OUTDIR [--notebooks NB...]``.

Every notebook of ``notebooks/`` (or those named) is executed from top to bottom in a fresh
kernel and exported to ``OUTDIR/NN_name.html``; ``OUTDIR/index.html`` lists the chapters.
Plots are embedded as images and 3D views (kr5lib.viz) carry their scene and the viewer
script inside the page, so the whole folder works from the disk, with no kernel, server or
network: the export's usual CDN links (require.js, the widget manager) are replaced by a local
stub, and MathJax, which typesets every formula of the text and every sympy output, is copied
into ``OUTDIR/assets/mathjax`` from the pip package jupyter-server-mathjax. Widgets (sliders) do
not show: they need a kernel. The notebooks are executed ``--jobs`` at a time (default 2), each
in its own kernel, whose sockets are encrypted (CurveZMQ) as in the course's lab.

A notebook that raises keeps its page, with the error in it, and is flagged in the index;
the command then exits with status 1 so that a build script notices.

>>> title_of({"cells": [{"cell_type": "markdown", "source": "# 02 · Forward kinematics\\n..."}]})
'02 · Forward kinematics'
"""
from __future__ import annotations

import argparse
import html
import os
import re
import sys
import time
from pathlib import Path

__all__ = ["build_site", "execute_notebook", "export_html", "title_of", "main"]

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_TIMEOUT_S = 300.0
_STUB = "assets/offline.js"
_INLINE_BACKEND = "module://matplotlib_inline.backend_inline"


def title_of(nb) -> str:
    """The first markdown heading of a notebook (its title), or '' when it has none."""
    for cell in nb["cells"]:
        if cell["cell_type"] == "markdown":
            src = cell["source"] if isinstance(cell["source"], str) else "".join(cell["source"])
            m = re.search(r"^#\s+(.+)$", src, re.M)
            if m:
                return m.group(1).strip()
    return ""


def _kernel_env(state_dir: Path) -> dict:
    env = dict(os.environ)
    env["MPLBACKEND"] = _INLINE_BACKEND           # plots inline even where a notebook does not ask
    env.pop("KR5_FAST", None)                      # the site shows the full course
    env.pop("KR5_GRADE_RESULTS", None)
    for var, sub in (("JUPYTER_CONFIG_DIR", "jupyter/config"), ("JUPYTER_DATA_DIR", "jupyter/data"),
                     ("JUPYTER_RUNTIME_DIR", "jupyter/runtime"), ("IPYTHONDIR", "ipython"),
                     ("MPLCONFIGDIR", "matplotlib")):
        env.setdefault(var, str(state_dir / sub))
        Path(env[var]).mkdir(parents=True, exist_ok=True)
    return env


def execute_notebook(path: Path, env: dict, timeout_s: float = DEFAULT_TIMEOUT_S):
    """Run a notebook in its own folder; returns (executed notebook, errors, seconds).

    ``errors`` lists ``(cell number, "Name: message")`` of the cells that raised, and the
    reason when the run was cut short (time out, dead kernel)."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    from jupyter_client.manager import KernelManager

    nb = nbformat.read(path, as_version=4)
    # encrypted kernel sockets, the setting ipykernel's "running over TCP without encryption" asks for
    km = KernelManager(kernel_name="python3", transport_encryption="auto")
    client = NotebookClient(nb, km=km, kernel_name="python3", allow_errors=True, timeout=int(timeout_s),
                            startup_timeout=60, resources={"metadata": {"path": str(path.parent)}})
    t0 = time.monotonic()
    errors = []
    try:
        client.execute(env=env)
    except CellTimeoutError:
        errors.append((None, f"timed out after {timeout_s:g} s"))
    except DeadKernelError:
        errors.append((None, "the kernel died"))
    finally:
        if km.has_kernel:                           # the client does not own a manager it was given
            km.shutdown_kernel(now=False)
    for i, cell in enumerate(nb.cells, 1):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error":
                errors.append((i, f"{out.get('ename')}: {str(out.get('evalue'))[:200]}"))
    return nb, errors, time.monotonic() - t0


#: MathJax 2.7 as the pip package jupyter-server-mathjax ships it: copied into the site, so that
#: every formula of the markdown and every sympy output is typeset with no network
MATHJAX_CONFIG = "TeX-AMS-MML_HTMLorMML-full,Safe"


def mathjax_dir() -> Path:
    """The folder of the MathJax.js that jupyter-server-mathjax installs."""
    import jupyter_server_mathjax

    return Path(jupyter_server_mathjax.__file__).resolve().parent / "static"


def _copy_mathjax(out: Path) -> None:
    import shutil

    shutil.copytree(mathjax_dir(), out / "assets" / "mathjax", dirs_exist_ok=True,
                    ignore=shutil.ignore_patterns("*.md", "test", "unpacked", "docs"))


# The package ships MathJax's STIX-Web web fonts only (not its TeX fonts): MathJax is told to use them.
_MATHJAX_FONTS = ('<script type="text/x-mathjax-config">MathJax.Hub.Config({"HTML-CSS": {availableFonts: [], '
                  'preferredFont: null, webFont: "STIX-Web", imageFont: null}, showMathMenu: false});</script>')


def export_html(nb, title: str, nav: str, mathjax: bool = True) -> str:
    """The executed notebook as one HTML page that needs nothing from the network.

    ``mathjax=False`` leaves the formulas as TeX (the script is the stub): a page for checks of
    the 3D views alone, which need not wait for the typesetting."""
    import copy

    from nbconvert import HTMLExporter

    nb = copy.deepcopy(nb)
    exporter = HTMLExporter(template_name="lab")
    exporter.mathjax_url = f"assets/mathjax/MathJax.js?config={MATHJAX_CONFIG}" if mathjax else _STUB
    for trait in ("require_js_url", "jquery_url", "mermaid_js_url",
                  "mermaid_layout_elk_js_url", "widget_renderer_url"):
        if exporter.has_trait(trait):
            setattr(exporter, trait, _STUB)
    if exporter.has_trait("jupyter_widgets_base_url"):
        exporter.jupyter_widgets_base_url = "assets/"
    body, _ = exporter.from_notebook_node(nb, resources={"metadata": {"name": title}})
    body = body.replace('<script src="assets/mathjax/', _MATHJAX_FONTS + '\n<script src="assets/mathjax/', 1)
    # No page of the site may fetch anything from elsewhere.
    body = re.sub(r'<script[^>]+src="https?://[^"]*"[^>]*>\s*</script>', "", body)
    body = re.sub(r'<link[^>]+href="https?://[^"]*"[^>]*>', "", body)
    return re.sub(r"(<body[^>]*>)", lambda m: m.group(1) + nav, body, count=1).replace(
        "</body>", nav + "</body>", 1)


def _nav(prev: tuple | None, nxt: tuple | None) -> str:
    parts = []
    if prev:
        parts.append(f'<a href="{prev[0]}">&larr; {html.escape(prev[1])}</a>')
    parts.append('<a href="index.html">contents</a>')
    if nxt:
        parts.append(f'<a href="{nxt[0]}">{html.escape(nxt[1])} &rarr;</a>')
    return ('<nav class="kr5-nav" style="font:14px sans-serif;padding:8px 16px;background:#eef2f7;'
            'display:flex;gap:2em;justify-content:center">' + "".join(parts) + "</nav>")


def _index(rows: list[dict]) -> str:
    items = []
    for r in rows:
        flag = (f' <span style="color:#b00">(errors: {html.escape("; ".join(r["errors"]))})</span>'
                if r["errors"] else "")
        counts = ", ".join(f"{n} {what}{'' if n == 1 else 's'}" for n, what in ((r["views"], "3D view"), (r["plots"], "plot")))
        items.append(f'<li><a href="{r["page"]}">{html.escape(r["title"] or r["page"])}</a> '
                     f'<small>({counts}, ran in {r["seconds"]:.1f} s)</small>{flag}</li>')
    return ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>KR 5 arc: off-line programming</title>"
            "<style>body{font:16px/1.5 sans-serif;max-width:48em;margin:2em auto;padding:0 1em}"
            "li{margin:.4em 0}</style></head><body>\n"
            "<h1>Off-line programming of the KUKA KR 5 arc</h1>\n"
            "<p>The executed course. Plots and 3D views work without a kernel (drag a view to turn it); "
            "open the notebooks in JupyterLab (<code>make lab</code>) to change and run them.</p>\n"
            "<ul style=\"list-style:none;padding:0\">\n" + "\n".join(items) + "\n</ul>\n</body></html>\n")


def _execute_one(args):
    path, env, timeout_s = args
    return execute_notebook(path, env, timeout_s)


def build_site(outdir, notebooks=None, timeout_s: float = DEFAULT_TIMEOUT_S, log=print, jobs: int = 2) -> list[dict]:
    """Execute (``jobs`` notebooks at a time) and export the notebooks into ``outdir``; one row per page."""
    import tempfile
    from concurrent.futures import ProcessPoolExecutor

    out = Path(outdir)
    (out / "assets").mkdir(parents=True, exist_ok=True)
    (out / _STUB).write_text("/* the site works offline: this stands in for scripts from the network */\n")
    _copy_mathjax(out)
    paths = [Path(p) for p in notebooks] if notebooks else sorted((ROOT / "notebooks").glob("*.ipynb"))
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"no such notebook: {', '.join(missing)}")
    rows, executed = [], []
    with tempfile.TemporaryDirectory(prefix="kr5-site-") as state:
        env = _kernel_env(Path(state))
        log(f"executing {len(paths)} notebooks, {max(1, jobs)} at a time ...")
        with ProcessPoolExecutor(max_workers=max(1, min(jobs, len(paths)))) as pool:
            for path, (nb, errors, seconds) in zip(paths, pool.map(_execute_one, [(p, env, timeout_s) for p in paths])):
                log(f"    {path.name}: ran in {seconds:.1f} s")
                executed.append((path, nb, errors, seconds))
    pages = [(p.with_suffix(".html").name, title_of(nb) or p.stem) for p, nb, _, _ in executed]
    for k, (path, nb, errors, seconds) in enumerate(executed):
        page, title = pages[k]
        nav = _nav(pages[k - 1] if k else None, pages[k + 1] if k + 1 < len(pages) else None)
        text = export_html(nb, title, nav)
        (out / page).write_text(text, encoding="utf-8")
        rows.append({"page": page, "title": title, "seconds": seconds,
                     "views": text.count('class="kr5-view"'),
                     "plots": len(re.findall(r'<img[^>]+src="data:image/png', text)),
                     "errors": [f"cell {c}: {m}" if c else m for c, m in errors]})
        log(f"    {page}: {rows[-1]['views']} views, {rows[-1]['plots']} plots, {seconds:.1f} s"
            + (f", ERRORS: {rows[-1]['errors']}" if errors else ""))
    (out / "index.html").write_text(_index(rows), encoding="utf-8")
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m kr5lib.site", description=__doc__.split("\n")[0].replace("``", ""))
    p.add_argument("outdir", help="folder to write the site into (e.g. site/, which git ignores)")
    p.add_argument("--notebooks", nargs="+", metavar="NB", help="only these notebooks (default: notebooks/*.ipynb)")
    p.add_argument("--jobs", type=int, default=2, metavar="N",
                   help="notebooks executed at a time, each in its own kernel (default 2)")
    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="S",
                   help=f"seconds a cell may run (default {DEFAULT_TIMEOUT_S:g})")
    args = p.parse_args(argv)
    try:
        rows = build_site(args.outdir, args.notebooks, args.timeout, jobs=args.jobs)
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    bad = [r["page"] for r in rows if r["errors"]]
    print(f"{len(rows)} pages in {args.outdir}/index.html" + (f"; with errors: {', '.join(bad)}" if bad else ""))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
