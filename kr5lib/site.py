"""A static site of the executed course: ``python -m kr5lib.site OUTDIR [--notebooks NB...]``.

Every notebook of ``notebooks/`` (or those named) is executed from top to bottom in a fresh
kernel and exported to ``OUTDIR/NN_name.html``; ``OUTDIR/index.html`` lists the chapters.
Plots are embedded as images and 3D views (kr5lib.viz) carry their scene and the viewer
script inside the page, so the whole folder works from the disk, with no kernel, server or
network: the export's usual CDN links (require.js, MathJax, the widget manager) are replaced
by a local stub. Equations are drawn as SVG images by matplotlib's mathtext (matrices as tables
of such images; what mathtext cannot draw stays as its LaTeX source), and widgets (sliders) do
not show: they need a kernel.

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

    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, kernel_name="python3", allow_errors=True, timeout=int(timeout_s),
                            startup_timeout=60, resources={"metadata": {"path": str(path.parent)}})
    t0 = time.monotonic()
    errors = []
    try:
        client.execute(env=env)
    except CellTimeoutError:
        errors.append((None, f"timed out after {timeout_s:g} s"))
    except DeadKernelError:
        errors.append((None, "the kernel died"))
    for i, cell in enumerate(nb.cells, 1):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error":
                errors.append((i, f"{out.get('ename')}: {str(out.get('evalue'))[:200]}"))
    return nb, errors, time.monotonic() - t0


_TEX_SUBS = [(r"\\le(?![a-zA-Z])", r"\\leq"), (r"\\ge(?![a-zA-Z])", r"\\geq"),
             (r"\\(?:text|operatorname)\{", r"\\mathrm{"), (r"\\,", r"\\ ")]
_CODE = re.compile(r"(```.*?```|`[^`\n]*`)", re.S)
_DISPLAY = re.compile(r"\$\$(.+?)\$\$", re.S)
_INLINE = re.compile(r"(?<![\\$])\$([^$\n]+?)\$(?!\$)")


_MATRIX = re.compile(r"(?:\\left\s*([\[(])\s*)?\\begin\{([pb]?matrix)\}(.*?)\\end\{\2\}(?:\s*\\right\s*[\])])?", re.S)


def _svg(tex: str, size: float, alt: str) -> str | None:
    """One piece of LaTeX as an <img> of its SVG drawn by mathtext, or None where it cannot."""
    import base64
    import io

    from matplotlib import mathtext
    from matplotlib.font_manager import FontProperties

    body = " ".join(tex.split())                  # mathtext reads one line
    for pattern, repl in _TEX_SUBS:
        body = re.sub(pattern, repl, body)
    if not body or "\\begin" in body or "\\\\" in body:
        return None
    buf = io.BytesIO()
    try:
        mathtext.math_to_image(f"${body}$", buf, format="svg", prop=FontProperties(size=size))
    except Exception:
        return None
    return (f'<img class="kr5-math" alt="{html.escape(alt)}" style="vertical-align:middle" '
            f'src="data:image/svg+xml;base64,{base64.b64encode(buf.getvalue()).decode()}">')


def _matrix_html(m, size: float) -> str | None:
    """A matrix environment as an HTML table of mathtext cells between brackets."""
    bracket = m.group(1) or ("(" if m.group(2) == "pmatrix" else "[")
    rows = [r.split("&") for r in re.split(r"\\\\", m.group(3)) if r.strip()]
    cells = []
    for row in rows:
        imgs = [_svg(c, size, c.strip()) if c.strip() else "" for c in row]
        if any(i is None for i in imgs):
            return None
        cells.append("".join(f'<td style="padding:1px 6px;text-align:center;border:none">{i}</td>' for i in imgs))
    radius = "10px" if bracket == "(" else "0"
    return ('<table style="display:inline-table;vertical-align:middle;border-collapse:separate;margin:0 3px;'
            f'border-left:1.5px solid #222;border-right:1.5px solid #222;border-radius:{radius}">'
            + "".join(f"<tr>{c}</tr>" for c in cells) + "</table>")


def render_math(tex: str, display: bool = False) -> str | None:
    """LaTeX as inline SVG images (matplotlib's mathtext), or None where mathtext cannot.

    Display math may hold matrices (pmatrix, bmatrix, sympy's \\left[\\begin{matrix}): they become
    tables of images; its equation number ``\\tag{4.3}`` becomes "(4.3)" on the right.

    >>> render_math(r"\\theta_2 = \\pm\\cos^{-1} c").startswith('<img class="kr5-math"')
    True
    >>> "<table" in render_math(r"R = \\begin{pmatrix} a & b \\\\ c & d \\end{pmatrix}", display=True)
    True
    >>> render_math(r"\\begin{cases} a \\end{cases}") is None
    True
    """
    tag = re.search(r"\\tag\{([^}]*)\}", tex)
    body = re.sub(r"\\tag\{[^}]*\}", "", tex).strip()
    size = 14 if display else 11.5
    pieces, pos = [], 0
    for m in (_MATRIX.finditer(body) if display else ()):
        before = body[pos:m.start()].strip()
        if before:
            pieces.append(_svg(before, size, before))
        pieces.append(_matrix_html(m, size))
        pos = m.end()
    rest = body[pos:].strip()
    if rest or not pieces:
        pieces.append(_svg(rest, size, tex.strip()))
    if any(p is None for p in pieces):
        return None
    if not display:
        return pieces[0]
    number = f'<span style="position:absolute;right:0;top:40%">({html.escape(tag.group(1))})</span>' if tag else ""
    return ('<div style="position:relative;text-align:center;margin:.6em 0">' + "".join(pieces) + number + "</div>")


def _math_to_images(markdown: str) -> str:
    """Markdown with its $$...$$ and $...$ turned into images (code spans left alone); what
    mathtext cannot draw stays as its LaTeX source in a code box."""
    def display(m):
        out = render_math(m.group(1), display=True)
        return "\n\n" + (out or f'<pre class="kr5-tex">{html.escape(m.group(0))}</pre>') + "\n\n"

    def inline(m):
        return render_math(m.group(1)) or f"<code>{html.escape(m.group(0))}</code>"

    parts = _CODE.split(markdown)
    for i in range(0, len(parts), 2):
        parts[i] = _INLINE.sub(inline, _DISPLAY.sub(display, parts[i]))
    return "".join(parts)


def _latex_output_to_image(out) -> None:
    """A text/latex output (sympy's) drawn as an image; its plain text where mathtext cannot."""
    data = out.get("data", {})
    if "text/latex" not in data:
        return
    tex = data.pop("text/latex")
    tex = tex if isinstance(tex, str) else "".join(tex)
    tex = tex.strip().strip("$").replace("\\displaystyle", "").strip()
    img = render_math(tex, display=True)
    if img and "text/html" not in data:
        data["text/html"] = img


def export_html(nb, title: str, nav: str) -> str:
    """The executed notebook as one HTML page that needs nothing from the network."""
    import copy

    from nbconvert import HTMLExporter

    nb = copy.deepcopy(nb)
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            cell.source = _math_to_images(cell.source)
        for out in cell.get("outputs", []):
            _latex_output_to_image(out)

    exporter = HTMLExporter(template_name="lab")
    for trait in ("require_js_url", "mathjax_url", "jquery_url", "mermaid_js_url",
                  "mermaid_layout_elk_js_url", "widget_renderer_url"):
        if exporter.has_trait(trait):
            setattr(exporter, trait, _STUB)
    if exporter.has_trait("jupyter_widgets_base_url"):
        exporter.jupyter_widgets_base_url = "assets/"
    body, _ = exporter.from_notebook_node(nb, resources={"metadata": {"name": title}})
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


def build_site(outdir, notebooks=None, timeout_s: float = DEFAULT_TIMEOUT_S, log=print) -> list[dict]:
    """Execute and export the notebooks into ``outdir``; returns one row per page for the index."""
    import tempfile

    out = Path(outdir)
    (out / "assets").mkdir(parents=True, exist_ok=True)
    (out / _STUB).write_text("/* the site works offline: this stands in for scripts from the network */\n")
    paths = [Path(p) for p in notebooks] if notebooks else sorted((ROOT / "notebooks").glob("*.ipynb"))
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise FileNotFoundError(f"no such notebook: {', '.join(missing)}")
    rows, executed = [], []
    with tempfile.TemporaryDirectory(prefix="kr5-site-") as state:
        env = _kernel_env(Path(state))
        for i, path in enumerate(paths, 1):
            log(f"[{i}/{len(paths)}] executing {path.name} ...")
            nb, errors, seconds = execute_notebook(path, env, timeout_s)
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
    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="S",
                   help=f"seconds a cell may run (default {DEFAULT_TIMEOUT_S:g})")
    args = p.parse_args(argv)
    try:
        rows = build_site(args.outdir, args.notebooks, args.timeout)
    except FileNotFoundError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    bad = [r["page"] for r in rows if r["errors"]]
    print(f"{len(rows)} pages in {args.outdir}/index.html" + (f"; with errors: {', '.join(bad)}" if bad else ""))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
