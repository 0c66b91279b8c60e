"""The student's working folder: copies of notebooks/ and exercises/ that `make lab` opens.

JupyterLab saves what it runs (outputs, answers, the kernel's metadata) into the file it opened;
so the lab never opens the course's own files. ``make lab`` calls :func:`prepare` first:

- on the first start it copies notebooks/ and exercises/ into the working folder (``work/``,
  ignored by git) and keeps a record of each file as copied (``work/.course/``);
- on later starts it keeps every copy as it is and copies only what is missing (a new chapter,
  or a copy the student deleted or renamed to have it afresh);
- when the course has a new version of a file (after ``git pull``), a copy the student has not
  edited (the same cell sources as the version it was made from: outputs do not count) is
  replaced by the new version; an edited copy is kept, and the start says how to take the new
  version in without losing the work: rename the copy, start again.

    python -m kr5lib.lab WORK        # what make lab runs; prints one line per change

>>> import tempfile, pathlib
>>> root = pathlib.Path(tempfile.mkdtemp())
>>> (root / "notebooks").mkdir(); (root / "exercises").mkdir()
>>> _ = (root / "notebooks" / "00_a.ipynb").write_text(_EMPTY)
>>> prepare(root, root / "work")
['copied notebooks/00_a.ipynb into work/notebooks/']
>>> prepare(root, root / "work")
[]
"""
from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

__all__ = ["FOLDERS", "prepare", "cell_sources"]

#: The course folders a student works in (each copied whole, files only).
FOLDERS = ("notebooks", "exercises")
_RECORD = ".course"
_EMPTY = '{"cells": [], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}\n'


def cell_sources(path: Path):
    """What a student writes in a notebook: its cells' types and sources (not outputs, not metadata).
    A file that is not a notebook counts by its bytes."""
    try:
        nb = json.loads(Path(path).read_text(encoding="utf-8"))
        return [(c.get("cell_type"), "".join(c.get("source", ""))) for c in nb["cells"]]
    except (ValueError, KeyError, TypeError, AttributeError):
        return Path(path).read_bytes()


def _same_bytes(a: Path, b: Path) -> bool:
    return a.is_file() and b.is_file() and a.read_bytes() == b.read_bytes()


def _copy(src: Path, dst: Path) -> None:
    """Copy through a temporary name, so that an interrupted start leaves no half-written copy."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(f".{dst.name}.part")
    shutil.copyfile(src, tmp)
    tmp.replace(dst)


def prepare(root: Path, work: Path) -> list[str]:
    """Make or bring up to date the working folder ``work`` from the course in ``root``; returns
    what it did, one line each (nothing when every copy is already there and current)."""
    root, work = Path(root).resolve(), Path(work).resolve()
    try:
        shown = work.relative_to(root)
    except ValueError:
        shown = work
    said = []
    for folder in FOLDERS:
        for src in sorted(p for p in (root / folder).iterdir() if p.is_file() and not p.name.startswith(".")):
            rel = Path(folder) / src.name
            mine, record = work / rel, work / _RECORD / rel
            if not mine.exists():
                _copy(src, mine)
                _copy(src, record)
                said.append(f"copied {rel} into {shown / folder}/")
            elif not record.exists():
                # a copy made before records were kept, or by hand: the student's; only recorded now
                _copy(src, record)
            elif not _same_bytes(src, record):       # the course has a new version of this file
                if cell_sources(mine) == cell_sources(record):
                    _copy(src, mine)
                    _copy(src, record)
                    said.append(f"updated {shown / rel} to the course's new version (you had not edited it)")
                else:
                    said.append(f"kept your {shown / rel}: the course has a new version of it; to take it in, "
                                f"rename your copy (say to {src.stem}-mine{src.suffix}) and start make lab again")
    return said


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m kr5lib.lab WORK_FOLDER", file=sys.stderr)
        return 2
    root = Path(__file__).resolve().parents[1]
    for line in prepare(root, Path(argv[0])):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
