"""The seed index: every equation, table and figure of the seed report that the course uses, with
the kr5lib functions and the chapter cells that reproduce it (docs/seed-index.md).

It is generated, never written by hand: the library's docstrings cite the report ("seed eq. 4.8",
"Table 4.1", "Fig. 4.10-4.11"), and the chapters cite it in their text and code. This module reads
both (the library with ast, without importing it; the notebooks as JSON) and writes the index:

    python -m kr5lib.seedindex docs/seed-index.md            # write it
    python -m kr5lib.seedindex docs/seed-index.md --check    # exit 1 if the file is not what it writes

:data:`ITEMS` is the report's list of numbered equations, tables and figures, with what each
shows; a citation of anything else is an error (tests/test_seed_index.py).

>>> refs("the DH transform, seed eq. 2.1; eq. 4.3-4.4 and Fig. 4.10, 4.11; Table 4.1")
['eq. 2.1', 'eq. 4.3', 'eq. 4.4', 'Fig. 4.10', 'Fig. 4.11', 'Table 4.1']
"""
from __future__ import annotations

import ast
import json
import re
import sys
from pathlib import Path

__all__ = ["ITEMS", "REPORT", "refs", "library_citations", "chapter_citations", "index_text", "main"]

ROOT = Path(__file__).resolve().parent.parent

#: how the course names the report (chapter 00)
REPORT = ("*Off-line Programming of Industrial Robot*, B.Tech project report (part 1), IIT Delhi, "
          "the course's seed report")

#: every numbered equation, table and figure of the report: key -> (section, what it shows)
ITEMS = {
    "Fig. 1.1": ("1", "the off-line programming workflow"),
    "Table 2.1": ("2.1", "the DH parameters of the KR 5 arc (with the alpha5 typo)"),
    "eq. 2.1": ("2.2", "the DH transform of one link and the chain T_0^i = T_0^(i-1) T_(i-1)^i"),
    "eq. 2.3": ("2.3", "the cycloid joint trajectory theta(t)"),
    "Fig. 2.1": ("2.4", "the eight inverse kinematics solutions of the 6R robot"),
    "Fig. 4.1": ("4.1.1", "the Simulink block diagram of the 2R robot"),
    "Fig. 4.2": ("4.1.1", "the SimMechanics animation of the 2R robot"),
    "eq. 4.1": ("4.1.1", "the 2R forward kinematics, x"),
    "eq. 4.2": ("4.1.1", "the 2R forward kinematics, y"),
    "eq. 4.3": ("4.1.1", "the 2R inverse kinematics, theta2 = +-acos(...)"),
    "eq. 4.4": ("4.1.1", "the 2R inverse kinematics, theta1 = atan2(y, x) - atan(...)"),
    "Fig. 4.3": ("4.1.2", "the bug algorithm application"),
    "Fig. 4.4": ("4.1.3", "a PTP AXIS move with common joint velocity, every axis in step"),
    "Fig. 4.5": ("4.1.3", "each axis moved through 30 deg at 20 % of its speed"),
    "Table 4.1": ("4.1.3", "the axis ranges and maximum speeds (rated and light payload)"),
    "Table 4.2": ("4.1.3", "the DH angles to the KUKA axis angles"),
    "Fig. 4.6": ("4.2.1", "the Simulink block diagram of the KR 5 links and joints"),
    "Fig. 4.7": ("4.2.1", "the cycloid input of the revolute joint actuators"),
    "Fig. 4.8": ("4.2.1", "the KR 5 animated in SimMechanics (the base coordinate system)"),
    "Fig. 4.9": ("4.2.2", "the program and data files and how control flows between them"),
    "eq. 4.5": ("4.2.3", "the cycloid angle at each time step"),
    "eq. 4.6": ("4.2.3", "the cycloid velocity at each time step (the $VEL_AXIS of each C_PTP)"),
    "Fig. 4.10": ("4.2.3", "A3's angle, robot (RSI) against the intended cycloid"),
    "Fig. 4.11": ("4.2.3", "A3's velocity, robot against intended: the rightward shift"),
    "eq. 4.7": ("4.2.4", "R = Rz(A) Ry(B) Rx(C), the orientation from A, B, C"),
    "eq. 4.8": ("4.2.4", "the wrist centre P_W = P - b6 R z"),
    "eq. 4.9": ("4.2.4", "theta1 from the wrist centre, and theta1 + pi"),
    "eq. 4.10": ("4.2.4", "R_3^6 = (R_0^3)^-1 R"),
    "eq. 4.11": ("4.2.4", "R_3^6 in theta4..theta6 (the wrist angles)"),
}

_KINDS = {"eq": "eq.", "eqs": "eq.", "eqn": "eq.", "eqns": "eq.", "equation": "eq.", "equations": "eq.",
          "table": "Table", "tables": "Table", "fig": "Fig.", "figs": "Fig.", "figure": "Fig.", "figures": "Fig."}
_NUM = r"\d+\.\d+"
_REF = re.compile(r"\b(eqs?|eqns?|equations?|tables?|figs?|figures?)\.?\s*"
                  rf"({_NUM}(?:\s*(?:-|–|,|and|to)\s*{_NUM})*)", re.IGNORECASE)


def refs(text):
    """The report items a text cites, in order, ranges spelled out: ``['eq. 4.3', 'eq. 4.4']``.

    Only numbers of the report's own form (chapter.number) after eq./Table/Fig. (any case, any
    plural) count; "eq. 4.3-4.5" is 4.3, 4.4 and 4.5.
    """
    out = []
    for m in _REF.finditer(text):
        kind = _KINDS[m.group(1).lower()]
        parts = re.split(r"\s*(-|–|,|and|to)\s*", m.group(2))
        nums, seps = parts[0::2], [""] + parts[1::2]
        for num, sep in zip(nums, seps):
            chapter, n = (int(v) for v in num.split("."))
            if sep in ("-", "–", "to") and out:
                prev_chapter, prev = (int(v) for v in out[-1].split()[-1].split("."))
                if prev_chapter == chapter:
                    out += [f"{kind} {chapter}.{k}" for k in range(prev + 1, n)]
            out.append(f"{kind} {chapter}.{n}")
    seen = []
    for r in out:
        if r not in seen:
            seen.append(r)
    return seen


def _modules(lib):
    for path in sorted(lib.rglob("*.py")):
        parts = ("kr5lib",) + path.relative_to(lib).with_suffix("").parts
        if parts[-1] == "__main__":
            continue
        yield ".".join(parts[:-1] if parts[-1] == "__init__" else parts), path


def library_citations(root=ROOT):
    """{item: [qualified name, ...]} from the docstrings of kr5lib's modules, classes and functions.

    Public names only (none of their parts starting with an underscore): the index points a
    reader at what they can call. A module's constant documented by ``#:`` comment lines above
    it (``#: the axis ranges of Table 4.1``) counts as documented by them.
    """
    found = {}
    for module, path in _modules(Path(root) / "kr5lib"):
        if module == "kr5lib.seedindex":
            continue                    # its own examples are not citations
        source = path.read_text(encoding="utf-8")
        tree = ast.parse(source, str(path))
        lines = source.splitlines()
        for node in tree.body:
            targets = (node.targets if isinstance(node, ast.Assign)
                       else [node.target] if isinstance(node, ast.AnnAssign) else [])
            names = [n for t in targets for n in ([t] if isinstance(t, ast.Name) else getattr(t, "elts", []))
                     if isinstance(n, ast.Name) and not n.id.startswith("_")]
            k, doc = node.lineno - 2, []
            while names and k >= 0 and lines[k].lstrip().startswith("#:"):
                doc.insert(0, lines[k].lstrip()[2:])
                k -= 1
            for r in refs(" ".join(doc)):
                found.setdefault(r, []).extend(f"{module}.{n.id}" for n in names)

        def visit(node, name):
            doc = ast.get_docstring(node, clean=False) or ""
            for r in refs(doc):
                found.setdefault(r, []).append(name)
            for child in node.body if hasattr(node, "body") else ():
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                    if not child.name.startswith("_"):
                        visit(child, f"{name}.{child.name}")

        visit(tree, module)
    return found


def chapter_citations(root=ROOT):
    """{item: [(notebook, cell number from 1, cell id, heading), ...]}: the chapter cells that reproduce it.

    A cell cites an item in its text (markdown) or its code (a comment or a string). A code cell
    that cites it is listed; a text cell that cites it stands for the code cell that follows it
    in the same section (itself when none does). A chapter's opening cell, which names what the
    chapter covers, counts only when no other cell of the chapter cites the item. The heading is
    the last markdown heading at or above the cell, so a reader finds the place by its title.
    """
    found = {}
    for path in sorted((Path(root) / "notebooks").glob("[0-9][0-9]_*.ipynb")):
        nb = json.loads(path.read_text(encoding="utf-8"))
        cells, heading = [], ""
        for k, cell in enumerate(nb["cells"], start=1):
            src = "".join(cell["source"]) if isinstance(cell["source"], list) else cell["source"]
            heads = [ln.lstrip("#").strip() for ln in src.splitlines()
                     if cell["cell_type"] == "markdown" and ln.startswith("#")]
            new_section = bool(heads)
            heading = heads[-1] if heads else heading
            cells.append((k, cell["cell_type"], cell.get("id", ""), heading, new_section, refs(src)))
        citing = {}
        for i, cell in enumerate(cells):
            for r in cell[5]:
                citing.setdefault(r, []).append(i)
        for r, where in citing.items():
            places = []
            for i in [i for i in where if i > 0] or where:
                k, kind, cid, head = cells[i][:4]
                if kind == "markdown":
                    for nxt in cells[i + 1:]:
                        if nxt[4]:               # a new section begins: no code cell in this one
                            break
                        if nxt[1] == "code":
                            k, cid, head = nxt[0], nxt[2], nxt[3]
                            break
                if (k, cid, head) not in places:
                    places.append((k, cid, head))
            found.setdefault(r, []).extend((path.name, k, cid, head) for k, cid, head in places)
    return found


def _key(item):
    kind, num = item.split()
    chapter, n = (int(v) for v in num.split("."))
    return chapter, n, {"eq.": 0, "Table": 1, "Fig.": 2}[kind]


def index_text(root=ROOT):
    """The text of docs/seed-index.md."""
    lib, chapters = library_citations(root), chapter_citations(root)
    used = sorted(set(lib) | set(chapters), key=_key)
    lines = ["# The seed report, item by item",
             "",
             "Generated by `python -m kr5lib.seedindex docs/seed-index.md` from the docstrings of kr5lib",
             "and the chapters' text; do not edit by hand (tests/test_seed_index.py checks it is up to date).",
             "",
             f"The report is {REPORT}. Each equation, table and figure the course uses is listed with the",
             "kr5lib functions whose docstrings cite it and the chapter cells that cite it (notebook, cell",
             "number counted from 1, the section it stands in).",
             ""]
    for item in used:
        section, what = ITEMS.get(item, ("?", "NOT AN ITEM OF THE REPORT"))
        lines.append(f"## {item}: {what} (section {section})")
        lines.append("")
        names = lib.get(item, [])
        lines.append("- kr5lib: " + (", ".join(f"`{n}`" for n in names) if names else "(no function cites it)"))
        cells = chapters.get(item, [])
        if cells:
            lines.append("- chapters: " + "; ".join(f"{nb} cell {k} ({head or 'top'})" for nb, k, _, head in cells))
        else:
            lines.append("- chapters: (no chapter cites it)")
        lines.append("")
    unused = [i for i in sorted(ITEMS, key=_key) if i not in used]
    if unused:
        lines.append("## Not used by the course")
        lines.append("")
        lines += [f"- {i}: {ITEMS[i][1]} (section {ITEMS[i][0]})" for i in unused]
        lines.append("")
    return "\n".join(lines)


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    check = "--check" in argv
    paths = [a for a in argv if a != "--check"]
    if len(paths) != 1:
        print("usage: python -m kr5lib.seedindex docs/seed-index.md [--check]", file=sys.stderr)
        return 2
    path, text = Path(paths[0]), index_text()
    if check:
        if not path.is_file() or path.read_text(encoding="utf-8") != text:
            print(f"{path}: not up to date; run python -m kr5lib.seedindex {path}", file=sys.stderr)
            return 1
        return 0
    path.write_text(text, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
