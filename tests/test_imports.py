"""kr5lib's import graph: no circle among its modules, counting the imports inside functions.

A circle works in Python only when one of its imports is hidden in a function, and then breaks
the day someone moves that import to the top: the layers of the library (dh, ik, kuka, velocity,
trajectory, motion, krl, model/meshes/cell, dynamics, viz, grading) import downwards only.
The graph is read from the source with ast, so an import inside a function counts as any other.
"""
import ast
from pathlib import Path

import pytest

LIB = Path(__file__).resolve().parents[1] / "kr5lib"


def _modules():
    """{'kr5lib.x.y': path} for every module of the package."""
    out = {}
    for path in sorted(LIB.rglob("*.py")):
        parts = ("kr5lib",) + path.relative_to(LIB).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _target(name):
    """The module an import of ``name`` loads: the name itself, or the package that holds it."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def kr5lib_imports(module):
    """[(imported module, line, inside a function, the source line)] of every import of kr5lib."""
    path = MODULES[module]
    return imports_in(path.read_text(encoding="utf-8"), module, path.name == "__init__.py", str(path))


def imports_in(source, module, is_package=False, filename="<source>"):
    """:func:`kr5lib_imports` of a module's source text, one entry per imported module and line."""
    lines = source.splitlines()
    tree = ast.parse(source, filename)
    package = module if is_package else module.rpartition(".")[0]
    found = []

    def visit(node, in_function):
        for child in ast.iter_child_nodes(node):
            inner = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            names = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")
                    base = base[:len(base) - (child.level - 1)]
                    stem = ".".join(base + ([child.module] if child.module else []))
                else:
                    stem = child.module or ""
                # `from pkg import name`: name may be a module of pkg, or something pkg defines
                names = [f"{stem}.{a.name}" if f"{stem}.{a.name}" in MODULES else stem for a in child.names]
            for name in names:
                if name == "kr5lib" or name.startswith("kr5lib."):
                    target = _target(name)
                    entry = (target, child.lineno, in_function, lines[child.lineno - 1])
                    if target and target != module and entry not in found:
                        found.append(entry)
            visit(child, inner)

    visit(tree, False)
    return found


def graph():
    return {m: sorted({t for t, *_ in kr5lib_imports(m)}) for m in MODULES}


def circles(edges):
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def strong(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            strong(v)
    return out


def test_the_reader_finds_imports_at_the_top_inside_functions_and_relative_ones():
    source = "\n".join([
        "import numpy as np",
        "from . import kuka",
        "from .ik import two_r, wrist_centre",
        "from kr5lib.krl import program",
        "def f():",
        "    from kr5lib import cell, motion  # inside a function",
        "    import kr5lib.trajectory",
        "    return lambda: __import__('json')",
        "class C:",
        "    def g(self):",
        "        from ..krl.emit import write_program",
    ])
    got = [(t, line, inner) for t, line, inner, _ in imports_in(source, "kr5lib.krl.replay")]
    assert got == [("kr5lib.krl", 2, False), ("kr5lib.krl", 3, False), ("kr5lib.krl.program", 4, False),
                   ("kr5lib.cell", 6, True), ("kr5lib.motion", 6, True), ("kr5lib.trajectory", 7, True),
                   ("kr5lib.krl.emit", 11, True)]
    got = [(t, line, inner) for t, line, inner, _ in imports_in(source, "kr5lib.velocity")]
    assert got[:2] == [("kr5lib.kuka", 2, False), ("kr5lib.ik", 3, False)]


def test_circles_are_found():
    assert circles({"a": ["b"], "b": ["c"], "c": ["a"], "d": ["a"]}) == [["a", "b", "c"]]
    assert circles({"a": ["b"], "b": [], "c": ["a"]}) == []


def test_no_circle_among_kr5lib_modules():
    found = circles(graph())
    detail = []
    for comp in found:
        for m in comp:
            for t, line, inner, text in kr5lib_imports(m):
                if t in comp:
                    where = "inside a function" if inner else "at the top"
                    detail.append(f"{MODULES[m].relative_to(LIB.parent)}:{line}: {m} -> {t} ({where}): {text.strip()}")
    assert not found, "import circles: " + "; ".join(" <-> ".join(c) for c in found) + "\n" + "\n".join(detail)


def test_model_and_meshes_import_one_way():
    g = graph()
    assert "kr5lib.model" in g["kr5lib.meshes"]
    assert "kr5lib.meshes" not in g["kr5lib.model"]


if __name__ == "__main__":          # the imports of kr5lib inside functions, as a list
    rows = sorted({(m, line, text.strip()) for m in MODULES for _, line, inner, text in kr5lib_imports(m) if inner})
    for m, line, text in rows:
        print(f"{MODULES[m].relative_to(LIB.parent)}:{line}: {text}")
    print(f"{len(rows)} import statements of kr5lib inside functions")
