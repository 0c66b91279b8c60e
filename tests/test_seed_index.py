"""docs/seed-index.md: generated from the docstrings and the chapters, up to date, and every name
and every reference in it real."""
import importlib
import json
from pathlib import Path

import pytest

from kr5lib import seedindex

ROOT = Path(__file__).resolve().parents[1]
INDEX = ROOT / "docs" / "seed-index.md"


def test_the_index_is_up_to_date():
    assert INDEX.read_text(encoding="utf-8") == seedindex.index_text(), (
        "docs/seed-index.md is not what the docstrings and chapters give: "
        "run python -m kr5lib.seedindex docs/seed-index.md")
    assert seedindex.main([str(INDEX), "--check"]) == 0


def test_every_name_in_the_index_resolves():
    names = sorted({n for ns in seedindex.library_citations().values() for n in ns})
    assert len(names) > 60
    for name in names:
        parts = name.split(".")
        # the longest importable prefix is the module, the rest attributes of it
        for cut in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:cut]))
                break
            except ModuleNotFoundError:
                continue
        for attr in parts[cut:]:
            assert hasattr(obj, attr), f"{name}: {'.'.join(parts[:cut])} has no {attr}"
            obj = getattr(obj, attr)


def test_every_reference_is_an_item_of_the_report():
    lib, chapters = seedindex.library_citations(), seedindex.chapter_citations()
    unknown = {r: lib.get(r, []) + [f"{nb} cell {k}" for nb, k, _, _ in chapters.get(r, [])]
               for r in set(lib) | set(chapters) if r not in seedindex.ITEMS}
    assert not unknown, f"citations of what the report does not have: {unknown}"
    assert "NOT AN ITEM" not in INDEX.read_text(encoding="utf-8")


def test_every_item_a_chapter_uses_has_a_function_that_cites_it():
    lib, chapters = seedindex.library_citations(), seedindex.chapter_citations()
    assert len(chapters) >= 20
    missing = sorted(set(chapters) - set(lib))
    assert not missing, f"items the chapters use that no kr5lib docstring cites: {missing}"
    # the ideas of the seed each have their function, by name
    for item, name in [("eq. 2.1", "kr5lib.dh.dh_transform"), ("Table 2.1", "kr5lib.dh.DHChain"),
                       ("Table 4.1", "kr5lib.kuka.LIMITS"), ("Table 4.2", "kr5lib.kuka.axes_to_dh"),
                       ("eq. 4.3", "kr5lib.ik.two_r"), ("eq. 4.8", "kr5lib.ik.wrist_centre"),
                       ("eq. 4.11", "kr5lib.ik.wrist_angles"), ("eq. 4.7", "kr5lib.kuka.abc_to_matrix"),
                       ("eq. 2.3", "kr5lib.trajectory.cycloid"), ("Fig. 4.11", "kr5lib.motion.servo_measured"),
                       ("eq. 4.9", "kr5lib.kuka.inverse")]:
        assert name in lib.get(item, []), (item, name)


def test_every_chapter_cell_in_the_index_is_there():
    for item, cells in seedindex.chapter_citations().items():
        for nb, k, cid, _ in cells:
            cell = json.loads((ROOT / "notebooks" / nb).read_text(encoding="utf-8"))["cells"][k - 1]
            assert cell.get("id", "") == cid, (item, nb, k)


def test_a_citation_of_what_the_report_does_not_have_is_caught(tmp_path):
    (tmp_path / "kr5lib").mkdir()
    (tmp_path / "kr5lib" / "x.py").write_text(
        '"""A module."""\n\n#: the speeds of Table 4.1\nSPEED = 1\n\n\n'
        'def f():\n    """The wrist, seed eq. 4.10-4.12."""\n\n\ndef _g():\n    """eq. 2.1"""\n', encoding="utf-8")
    (tmp_path / "notebooks").mkdir()
    nb = {"cells": [{"cell_type": "markdown", "id": "a", "source": ["# 01 · Title, eq. 4.1\n"]},
                    {"cell_type": "markdown", "id": "b", "source": ["## Part\n", "See Fig. 4.4."]},
                    {"cell_type": "code", "id": "c", "source": ["x = 1"]}],
          "metadata": {}, "nbformat": 4, "nbformat_minor": 5}
    (tmp_path / "notebooks" / "01_x.ipynb").write_text(json.dumps(nb), encoding="utf-8")
    lib = seedindex.library_citations(tmp_path)
    assert lib == {"Table 4.1": ["kr5lib.x.SPEED"], "eq. 4.10": ["kr5lib.x.f"], "eq. 4.11": ["kr5lib.x.f"],
                   "eq. 4.12": ["kr5lib.x.f"]}
    assert "eq. 4.12" not in seedindex.ITEMS
    assert seedindex.chapter_citations(tmp_path) == {
        "eq. 4.1": [("01_x.ipynb", 1, "a", "01 · Title, eq. 4.1")], "Fig. 4.4": [("01_x.ipynb", 3, "c", "Part")]}
    assert "eq. 4.12: NOT AN ITEM OF THE REPORT" in seedindex.index_text(tmp_path)


@pytest.mark.parametrize("text, want", [
    ("seed eq. 4.3-4.4", ["eq. 4.3", "eq. 4.4"]),
    ("Eqs. 4.5 and 4.6, Fig. 4.10, 4.11", ["eq. 4.5", "eq. 4.6", "Fig. 4.10", "Fig. 4.11"]),
    ("equation 4.11; Tables 2.1 and 4.2", ["eq. 4.11", "Table 2.1", "Table 4.2"]),
    ("eq. 4.7-4.11", ["eq. 4.7", "eq. 4.8", "eq. 4.9", "eq. 4.10", "eq. 4.11"]),
    ("1.5 s at 20 %, section 4.2.3", []),
])
def test_references_are_read_as_the_course_writes_them(text, want):
    assert seedindex.refs(text) == want
