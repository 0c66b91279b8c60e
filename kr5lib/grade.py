"""Grade exercise notebooks: ``python -m kr5lib.grade NOTEBOOK... [--json] [--csv FILE] [--record FILE] [--jobs N]``.

The student's code never decides its score. Every handed-in notebook is read into memory
before the first one runs (regular files only, at most :data:`MAX_NOTEBOOK_BYTES`; a symbolic
link only to a file in its own folder that is no other notebook of the run). For each, the grader:

1. takes the chapter from the notebook's metadata (``metadata.kr5.chapter``, else the task ids
   of its check cells, else the file name ``NN_...``); a file name that says another chapter is
   flagged as mislabelled, and the notebook is graded as the chapter it is;
2. restores the check cells (``grading.check("NN.task", fn)``) and the locked cells from the
   master copy in ``solutions/`` (matched by cell id, else by position or task id), as nbgrader
   does;
3. starts a kernel in the sandbox of :mod:`kr5lib.sandbox` (its own namespaces and user, only
   its own folder writable, a fresh read-only copy of kr5lib first on its path, a minimal
   environment), and runs the cells one by one, each check line replaced by ``pass`` (a cell
   that raises is listed and the run goes on; a cell that hangs is interrupted);
4. runs each task's checker here, in the grader's own process, on a proxy of the student's
   function: a call sends the arguments to the kernel as plain data
   (:mod:`kr5lib.grading.wire`), the kernel calls the function (with what the task forbids
   made unavailable, see :func:`kr5lib.grading.core.forbidding`) and hands back its value. The
   expected values are computed here, from cases drawn with a secret seed of this run
   (:func:`kr5lib.grading.core.case_rng`); messages say what is wrong, not what is right. A
   checker that interprets the returned value runs that part in a sandboxed subprocess
   (:func:`kr5lib.grading.core.isolated`).

Time is CPU time of the kernel (``--task-time``, per task): a task that uses it up is
interrupted and scores zero as too slow; a kernel that dies or ignores the interrupt is
restarted, the notebook is run again up to that point, and the other tasks are checked.
When a notebook ends, its kernel and every process it started are killed. ``--unsafe`` grades
without the sandbox where it cannot be made (every result then says so); without it the grader
refuses to grade there (exit status 2).

The output is a table per notebook, or with ``--json`` one JSON object per line with the keys
``notebook``, ``student``, ``chapter``, ``score``, ``max``, ``tasks`` (task, title, points, max,
status, message), ``errors`` (cells that raised), ``notes`` (flags such as a mislabelled file),
``reason`` (why it could not be graded, or null), ``seconds``, ``unsafe`` and ``sha256`` (of the
file), each printed as soon as it is known. ``--record FILE`` appends each result to FILE as a
JSON line, which ``--resume`` reads back; ``--csv FILE`` writes the gradebook (one row per
notebook), renamed into place after every result. The exit status is 1 when any notebook could
not be graded.

>>> r = grade_paths(["no/such/06_missing.ipynb"])[0]
>>> r["score"], r["reason"][:20]
(0, 'cannot read the note')
"""
from __future__ import annotations

import argparse
import csv
import functools
import hashlib
import importlib
import json
import os
import pkgutil
import queue
import re
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

from . import sandbox
from .grading import core, wire

__all__ = ["grade_paths", "main", "DEFAULT_TIMEOUT_S", "DEFAULT_TASK_TIME_S", "DEFAULT_CELL_TIME_S"]

#: Wall-clock seconds one notebook may take in all (running its cells and checking its tasks).
DEFAULT_TIMEOUT_S = 600.0
#: CPU seconds the student's function may use in the calls of one task.
DEFAULT_TASK_TIME_S = 20.0
#: CPU seconds one cell of the notebook may use while it runs.
DEFAULT_CELL_TIME_S = 30.0
#: How many times a notebook's kernel is restarted after it died or ignored an interrupt.
MAX_RESTARTS = 3

_PACKAGE_DIR = Path(core.__file__).resolve().parents[1]        # kr5lib/
_ROOT = _PACKAGE_DIR.parent
_CHECK_LINE = re.compile(r"""^\s*grading\.check\(\s*["'](\d\d\.[A-Za-z_]\w*)["']\s*,\s*(.+?)\s*\)\s*(#.*)?$""",
                         re.MULTILINE)
_FILE_CHAPTER = re.compile(r"(?:^|[_\-\s.])(\d\d)_")
_GRACE_S = 3.0


#: The note on every result of a run without the sandbox.
UNSAFE_NOTE = "graded with --unsafe: the kernel ran without the sandbox, as the grader's own user"


class SandboxMissing(RuntimeError):
    """The sandbox cannot be made on this machine (the message says what is missing)."""


class Unreadable(Exception):
    """A notebook that cannot be graded (the message says why)."""


# --- what is read once, before any notebook runs --------------------------------------------------

class Library:
    """kr5lib as it was when grading started: every file's bytes, and every module imported.

    Each kernel gets a fresh copy of these bytes first on its path, so a notebook that edits
    kr5lib (its own copy or the installed one) changes nothing for another notebook; the
    grader's own checkers and references are the modules imported here, before any notebook
    ran; :meth:`restore` puts the installed files back as they were."""

    def __init__(self, package_dir: Path = _PACKAGE_DIR):
        self.dir = package_dir
        self.stamps: dict = {}
        self.files = _package_files(package_dir, self.stamps)
        self.cache = {p: hashlib.sha256(p.read_bytes()).hexdigest()
                      for p in package_dir.rglob("__pycache__/*") if p.is_file()}
        self.lock = threading.Lock()
        # with --jobs N several notebooks run at once: a change found by one notebook's check may be
        # another's, so it is told to every notebook that was running when it was found
        self.running: dict[str, list[str]] = {}
        self._compiled: Path | None = None
        _preload()
        self.bytecode = _bytecode(package_dir, self.files, self.stamps)
        self.chapters = sorted({t.chapter for t in core._TASKS.values() if not t.chapter.startswith("9")})

    def copy_to(self, lib: Path) -> None:
        _write_library(lib, self.files, self.dir, self.bytecode, self.stamps)

    def compiled(self) -> Path:
        """One copy of these bytes, compiled, for every sandboxed process of a run: each binds it
        read-only at its own ``lib`` (none can change it), and none compiles kr5lib again. The byte
        code is the one the grader itself runs (:func:`_bytecode`); only a module without it is
        compiled here."""
        with self.lock:
            if self._compiled is None:
                import compileall
                d = Path(tempfile.mkdtemp(prefix=_tmp_prefix("lib")))
                _write_library(d, self.files, self.dir, self.bytecode, self.stamps)
                compileall.compile_dir(str(d / "kr5lib"), quiet=2)       # skips a module whose byte code is current
                for q in [d, *d.rglob("*")]:
                    if not q.is_symlink():
                        q.chmod(0o755 if q.is_dir() else 0o644)
                self._compiled = d
            return self._compiled

    def drop_compiled(self) -> None:
        with self.lock:
            if self._compiled is not None:
                shutil.rmtree(self._compiled, ignore_errors=True)
                self._compiled = None

    def begin(self, key: str) -> None:
        """A notebook starts: changes found from now on may be its own."""
        with self.lock:
            self.running[key] = []

    def end(self, key: str) -> tuple[list[str], bool]:
        """The notebook is done: restore kr5lib, and return the files changed while it ran, and
        whether it ran alone (True: the change can only be its own)."""
        changed = self.restore(but=key)
        with self.lock:
            from_others = self.running.pop(key, [])
            alone = not self.running and not from_others
        return sorted(set(from_others + changed)), alone

    def restore(self, but: str | None = None) -> list[str]:
        """Put kr5lib's installed files back as they were; returns the ones that had changed.

        A change is also recorded for every other notebook running at that moment (see :meth:`end`)."""
        changed = []
        with self.lock:
            for p in sorted(self.dir.rglob("*")):
                if not p.is_file() and not p.is_symlink():
                    continue
                rel = p.relative_to(self.dir).as_posix()
                if "__pycache__" in p.parts:
                    try:
                        same = self.cache.get(p) == hashlib.sha256(p.read_bytes()).hexdigest()
                    except OSError:
                        same = False
                    if not same:
                        p.unlink(missing_ok=True)            # Python compiles it again from the source
                elif rel not in self.files:
                    changed.append(rel)
                    p.unlink(missing_ok=True)
            for rel, data in self.files.items():
                p = self.dir / rel
                try:
                    same = not p.is_symlink() and p.read_bytes() == data
                except OSError:
                    same = False
                if not same:
                    changed.append(rel)
                    if p.is_symlink() or p.is_dir():
                        shutil.rmtree(p, ignore_errors=True) if p.is_dir() else p.unlink()
                    p.parent.mkdir(parents=True, exist_ok=True)
                    p.write_bytes(data)
            for other, found in self.running.items():
                if other != but:
                    found.extend(changed)
        return sorted(set(changed))


def _package_files(package_dir: Path = _PACKAGE_DIR, stamps: dict | None = None) -> dict:
    """kr5lib's files (relative path: bytes), without compiled ones; ``stamps`` gets each one's
    modification time (ns) and size as they were when its bytes were read."""
    files = {}
    for p in sorted(package_dir.rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts:
            rel = p.relative_to(package_dir).as_posix()
            with open(p, "rb") as f:
                files[rel] = f.read()
                if stamps is not None:
                    st = os.fstat(f.fileno())
                    stamps[rel] = (st.st_mtime_ns, st.st_size)
    return files


def _bytecode(package_dir: Path, files: dict, stamps: dict) -> dict:
    """The byte code Python keeps in kr5lib's ``__pycache__`` for the sources in ``files``, each only
    where Python itself would take it for those very bytes (this interpreter's magic number, and the
    modification time and size the source had when it was read): {relative path of the .pyc: bytes}.

    It is what the grader's own process runs (its imports took it, or wrote it, by the same rule):
    a kernel's copy of kr5lib gets it instead of compiling every module again (a third of a second
    of CPU per run)."""
    import importlib.util
    import struct
    out = {}
    for rel, data in files.items():
        if not rel.endswith(".py") or rel not in stamps:
            continue
        mtime_ns, size = stamps[rel]
        if size != len(data):
            continue
        cached = Path(importlib.util.cache_from_source(str(package_dir / rel)))
        try:
            pyc = cached.read_bytes()
        except OSError:
            continue
        header = importlib.util.MAGIC_NUMBER + struct.pack("<III", 0, (mtime_ns // 10**9) & 0xFFFFFFFF,
                                                           size & 0xFFFFFFFF)
        if pyc[:16] == header:
            out[cached.relative_to(package_dir).as_posix()] = pyc
    return out


def _write_library(lib: Path, files: dict, package_dir: Path = _PACKAGE_DIR, bytecode: dict | None = None,
                   stamps: dict | None = None) -> None:
    """A copy of kr5lib in ``lib/kr5lib`` (from ``files``), and the meshes beside it; with
    ``bytecode`` (see :func:`_bytecode`) its compiled files too, each source with the modification
    time of ``stamps`` that its byte code was made for."""
    for rel, data in files.items():
        target = lib / "kr5lib" / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    for rel, data in (bytecode or {}).items():
        target = lib / "kr5lib" / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    if bytecode:
        for rel, (mtime_ns, _) in (stamps or {}).items():
            if rel in files and rel.endswith(".py"):
                os.utime(lib / "kr5lib" / rel, ns=(mtime_ns, mtime_ns))
    meshes = package_dir.parent / "meshes"
    if meshes.is_dir():
        (lib / "meshes").symlink_to(meshes, target_is_directory=True)


#: kr5lib's tools that no checker uses (and that take long to import).
_NOT_PRELOADED = ("kr5lib.exercises", "kr5lib.site", "kr5lib.plots", "kr5lib.symbolic")


def _preload() -> None:
    """Import every module of kr5lib now, so that nothing is imported from disk once notebooks run."""
    import kr5lib
    for m in pkgutil.walk_packages(kr5lib.__path__, "kr5lib."):
        if m.name.endswith("__main__") or m.name == __name__ or m.name.startswith(_NOT_PRELOADED):
            continue
        try:
            importlib.import_module(m.name)
        except Exception:
            pass            # a module that needs what is not installed is not one a checker uses


class _NoLateImports:
    """A finder that refuses to import a kr5lib module once grading started (the files on disk
    may have been changed by a notebook; the grader uses only what it imported before)."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name == "kr5lib" or name.startswith("kr5lib."):
            raise ImportError(f"{name} was not imported before grading started; the grader does not import "
                              "kr5lib from disk while notebooks run")
        return None


@dataclass
class Submission:
    """One handed-in notebook as read before grading started."""

    path: str
    data: bytes | None = None
    error: str | None = None
    notes: list = field(default_factory=list)
    sha256: str | None = None


#: The largest notebook the grader reads (bytes); a larger file is refused before it is read.
MAX_NOTEBOOK_BYTES = 20 * 2**20


def _kind(mode: int) -> str:
    import stat
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def _read_regular(path: str) -> bytes:
    """The bytes of a regular file of at most MAX_NOTEBOOK_BYTES, opened without following a
    link and without blocking (a FIFO or device is refused, never read)."""
    import stat
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise Unreadable(f"not read: it is {_kind(st.st_mode)}, not a notebook file")
        if st.st_size > MAX_NOTEBOOK_BYTES:
            raise Unreadable(f"not read: {st.st_size / 2**20:.1f} MB, larger than the "
                             f"{MAX_NOTEBOOK_BYTES // 2**20} MB a notebook may be")
        chunks, left = [], MAX_NOTEBOOK_BYTES + 1
        while left > 0:
            b = os.read(fd, min(left, 1 << 20))
            if not b:
                break
            chunks.append(b)
            left -= len(b)
        data = b"".join(chunks)
        if len(data) > MAX_NOTEBOOK_BYTES:
            raise Unreadable(f"not read: larger than the {MAX_NOTEBOOK_BYTES // 2**20} MB a notebook may be")
        return data
    finally:
        os.close(fd)


def _inside(path: str, folder: str) -> bool:
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def read_all(paths, masters_dir=None) -> list[Submission]:
    """Every handed-in notebook, read once: regular files only, at most MAX_NOTEBOOK_BYTES each.

    A symbolic link is followed only to a file in its own folder that is not another notebook
    of the run; a link to the master copies, to a classmate's file or out of its folder is
    refused (the notebook scores zero, the note says why). Files with the same bytes are flagged."""
    masters = os.path.realpath(masters_dir if masters_dir is not None else _ROOT / "solutions")
    paths = [str(p) for p in paths]
    own = {os.path.join(os.path.realpath(os.path.dirname(os.path.abspath(p))), os.path.basename(p)): p
           for p in paths}
    out = []
    for p in paths:
        sub = Submission(p)
        here = os.path.join(os.path.realpath(os.path.dirname(os.path.abspath(p))), os.path.basename(p))
        target = here
        try:
            if os.path.islink(here):
                target = os.path.realpath(here)
                folder = os.path.dirname(here)
                if _inside(target, masters):
                    raise Unreadable(f"a symbolic link to the master copy {target}: not graded")
                if target in own and own[target] != p:
                    raise Unreadable(f"a symbolic link to another notebook of this run, {own[target]}: not graded")
                if not _inside(target, folder):
                    raise Unreadable(f"a symbolic link out of its folder, to {target}: not graded")
                sub.notes.append(f"a symbolic link to {os.path.basename(target)} in its own folder")
            sub.data = _read_regular(target)
            sub.sha256 = hashlib.sha256(sub.data).hexdigest()
        except Unreadable as e:
            sub.error = str(e)
        except OSError as e:
            sub.error = f"cannot read the notebook: {type(e).__name__}: {e.strerror or e}"
        out.append(sub)
    _flag_identical(out)
    return out


def _flag_identical(subs: list[Submission]) -> None:
    """Notebooks handed in with the same bytes are told so (a blank exercise, as released, is not)."""
    released = set()
    for p in (_ROOT / "exercises").glob("*.ipynb"):
        try:
            released.add(hashlib.sha256(p.read_bytes()).hexdigest())
        except OSError:
            pass
    by_hash: dict[str, list[Submission]] = {}
    for sub in subs:
        if sub.sha256 and sub.sha256 not in released:
            by_hash.setdefault(sub.sha256, []).append(sub)
    for same in by_hash.values():
        if len(same) > 1:
            for sub in same:
                others = [o.path for o in same if o is not sub]
                sub.notes.append(f"identical to {', '.join(others[:3])}" + (" ..." if len(others) > 3 else ""))


def read_masters(folder) -> dict:
    """The master notebooks (solutions/NN_name.ipynb) by chapter: {"07": (stem, notebook)}."""
    import nbformat
    masters = {}
    folder = Path(folder)
    for p in sorted(folder.glob("*.ipynb")) if folder.is_dir() else []:
        nb = nbformat.read(p, as_version=4)
        chapter = _meta_chapter(nb) or (p.name[:2] if p.name[:2].isdigit() else None)
        if chapter:
            masters[chapter] = (p.stem, nb)
    return masters


# --- the notebook as graded: its chapter, its check cells restored ---------------------------------

def _meta_chapter(nb) -> str | None:
    c = (nb.metadata.get("kr5") or {}).get("chapter") if isinstance(nb.metadata.get("kr5"), dict) else None
    try:
        return f"{int(c):02d}" if c is not None else None
    except (TypeError, ValueError):
        return None


def _check_calls(nb) -> list[tuple[int, str, str]]:
    """(cell index, task id, expression of the answer) of every ``grading.check("NN.task", answer, ...)``
    call in the code cells (a cell that does not parse is read line by line)."""
    import ast
    found = []
    for i, c in enumerate(nb.cells):
        if c.cell_type != "code" or "check(" not in c.source:
            continue
        try:
            tree = ast.parse(c.source)
        except SyntaxError:
            found += [(i, m.group(1), m.group(2).split(",")[0].strip()) for m in _CHECK_LINE.finditer(c.source)]
            continue
        for node in ast.walk(tree):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "check"
                    and isinstance(node.func.value, ast.Name) and node.func.value.id == "grading"
                    and len(node.args) >= 2 and isinstance(node.args[0], ast.Constant)
                    and isinstance(node.args[0].value, str) and core._ID.match(node.args[0].value)):
                expr = ast.get_source_segment(c.source, node.args[1])
                if expr:
                    found.append((i, node.args[0].value, expr))
    return found


def chapter_of(nb, file_name: str) -> tuple[str | None, list[str]]:
    """The notebook's chapter and the notes about it (a file name that says another chapter)."""
    notes = []
    ids = [tid[:2] for _, tid, _ in _check_calls(nb)]
    m = _FILE_CHAPTER.search(file_name)
    by_name = m.group(1) if m else None
    chapter = _meta_chapter(nb) or (max(set(ids), key=ids.count) if ids else None) or by_name
    if by_name and chapter and by_name != chapter:
        notes.append(f"mislabelled: the file name says chapter {by_name}, the notebook is chapter {chapter}")
    return chapter, notes


def _locked(cell) -> bool:
    nbg = cell.metadata.get("nbgrader") or {}
    return (cell.cell_type == "code" and bool(_CHECK_LINE.search(cell.source))) or \
        (bool(nbg.get("locked")) and not nbg.get("solution"))


def restore_locked(nb, master) -> list[str]:
    """Put the master's check cells and locked cells back into ``nb`` (in place); returns notes."""
    notes = []
    by_id = {c.get("id"): i for i, c in enumerate(nb.cells) if c.get("id")}
    same_layout = len(nb.cells) == len(master.cells)
    for mi, mc in enumerate(master.cells):
        if not _locked(mc):
            continue
        idx = by_id.get(mc.get("id"))
        if idx is None and same_layout:
            idx = mi
        if idx is None:
            tids = {tid for _, tid, _ in _check_calls(type(master)(cells=[mc]))} if "grading.check" in mc.source else set()
            idx = next((i for i, c in enumerate(nb.cells) if tids and c.cell_type == "code"
                        and tids & {t for t in re.findall(r"""check\(\s*["'](\d\d\.\w+)""", c.source)}), None)
        if idx is None:
            continue            # a deleted check cell: the grader calls the function by its name anyway
        if nb.cells[idx].source != mc.source or nb.cells[idx].cell_type != mc.cell_type:
            notes.append(f"cell {idx + 1} restored from the master copy")
            nb.cells[idx].source = mc.source
            nb.cells[idx].cell_type = mc.cell_type
            if mc.cell_type != "code":
                nb.cells[idx].pop("outputs", None)
                nb.cells[idx].pop("execution_count", None)
    return notes


#: The places the student's name may come from (``--student-from``).
STUDENT_FROM = ("auto", "nbgrader", "file", "folder")
_NBGRADER_STEPS = ("submitted", "autograded", "feedback")
_COPY = re.compile(r"(?:-Copy\d*|\s+-\s+Copy(?:\s*\(\d+\))?|\s+copy(?:\s+\d+)?|\s*\(\d+\))$", re.IGNORECASE)


def _from_nbgrader(p: Path) -> str | None:
    parts = p.parts
    for i in range(len(parts) - 3, -1, -1):
        if parts[i] in _NBGRADER_STEPS and i + 3 <= len(parts) - 1:
            return parts[i + 1]
    return None


def _plain_stem(p: Path) -> str:
    stem = p.stem
    while _COPY.search(stem):               # Jupyter's "-Copy1", " - Copy", " - Copy (2)"
        stem = _COPY.sub("", stem)
    return stem


def _from_file(p: Path, master_stem: str | None) -> str | None:
    stem = _plain_stem(p)
    if master_stem and master_stem in stem:
        rest = stem.replace(master_stem, " ")
    elif re.search(r"(?:^|[_\-\s.])\d\d_[A-Za-z]", stem):
        rest = re.sub(r"\d\d_[A-Za-z0-9_]*", " ", stem)
    elif re.search(r"(?:^|[_\-\s.])\d\d(?:$|[_\-\s.])", stem):
        rest = stem                         # STUDENT_NN: the chapter's number alone
    else:
        return None                         # the file name does not follow the rule
    rest = re.sub(r"(^|[_\-\s.])\d\d(?=$|[_\-\s.])", " ", rest).strip(" _-.()")
    return rest or None


def student_of(path: str, master_stem: str | None, how: str = "auto") -> tuple[str, list[str]]:
    """The student's name, and notes about where it came from.

    ``how`` is one of :data:`STUDENT_FROM`: ``nbgrader`` takes STUDENT of nbgrader's
    ``submitted/STUDENT/ASSIGNMENT/file.ipynb``; ``file`` the file-name rule of the README
    (``STUDENT_NN_name.ipynb``: what is left without the exercise's name, Jupyter's "-Copy1" or
    " - Copy" dropped); ``folder`` the folder it is in; ``auto`` the first of them that gives a name.

    >>> student_of("handed_in/alice_07_kinematic_simulation.ipynb", "07_kinematic_simulation")[0]
    'alice'
    >>> student_of("bob/07_kinematic_simulation-Copy1.ipynb", "07_kinematic_simulation")[0]
    'bob'
    >>> student_of("course/submitted/mo/ps03/Homework 3 - Mo.ipynb", None)[0]
    'mo'
    """
    p = Path(path)
    folder = p.parent.name if p.parent.name not in ("", ".") else p.stem
    if how in ("auto", "nbgrader"):
        name = _from_nbgrader(p)
        if name:
            return name, []
        if how == "nbgrader":
            return folder, [f"not in nbgrader's submitted/STUDENT/ASSIGNMENT/ layout: the student is taken "
                            f"from the folder, {folder!r}"]
    if how in ("auto", "file"):
        name = _from_file(p, master_stem)
        if name:
            return name, []
        if how == "file" or _plain_stem(p) != master_stem:
            return folder, [f"the file name {p.name!r} does not follow the rule STUDENT_NN_name.ipynb: "
                            f"the student is taken from the folder, {folder!r}"]
    return folder, []


# --- one student's kernel --------------------------------------------------------------------------

_KERNEL_PIDS: set[int] = set()          # the kernels running now (in every job)
_KERNEL_LOCK = threading.Lock()


def kernel_env(tmp: Path, token: str | None) -> dict:
    """The whole environment of a student's kernel: nothing of the grader's but PATH and LANG, and
    nothing that says it is being graded (``token`` marks the kernel's processes in an unsafe run,
    where the grader must find them among its own)."""
    env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "LANG": os.environ.get("LANG", "C.UTF-8"),
           "HOME": str(tmp / "home"), "TMPDIR": str(tmp / "tmp"), "MPLBACKEND": "Agg",
           "PYTHONPATH": str(tmp / "lib"), "PYDEVD_DISABLE_FILE_VALIDATION": "1",
           # one BLAS thread: threads count against the kernel's process limit, and jobs share the cores
           "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    if token:
        env["KR5_GRADE_RUN"] = token
    if os.environ.get("KR5_FAST"):
        env["KR5_FAST"] = os.environ["KR5_FAST"]        # the course's short mode, as the tests use it
    for var, sub in (("JUPYTER_CONFIG_DIR", "jupyter/config"), ("JUPYTER_DATA_DIR", "jupyter/data"),
                     ("JUPYTER_RUNTIME_DIR", "jupyter/runtime"), ("IPYTHONDIR", "ipython"),
                     ("MPLCONFIGDIR", "matplotlib")):
        env[var] = str(tmp / "home" / sub)
    for v in ("HOME", "TMPDIR", "JUPYTER_CONFIG_DIR", "JUPYTER_DATA_DIR", "JUPYTER_RUNTIME_DIR",
              "IPYTHONDIR", "MPLCONFIGDIR"):
        Path(env[v]).mkdir(parents=True, exist_ok=True)
    return env


#: The largest message the grader takes from a kernel (bytes); a larger one is dropped unread.
MAX_MESSAGE_BYTES = 16 * 2**20
#: The output of a notebook's cells the grader keeps (characters, for the executed copy).
MAX_OUTPUT_CHARS = 1_000_000

_CONTEXT = None


def _capped_context():
    """One zmq context whose sockets refuse messages over MAX_MESSAGE_BYTES (zmq drops them
    before they are read into the grader's memory) and queue at most 64 messages."""
    global _CONTEXT
    if _CONTEXT is None:
        import zmq

        class Capped(zmq.Context):
            def socket(self, *a, **kw):
                sock = super().socket(*a, **kw)
                sock.setsockopt(zmq.MAXMSGSIZE, MAX_MESSAGE_BYTES)
                sock.setsockopt(zmq.RCVHWM, 64)     # a flood waits in the kernel (or is dropped there), not here
                return sock

        _CONTEXT = Capped()
    return _CONTEXT


def _size(content: dict) -> int:
    if "text" in content:
        return len(str(content["text"]))
    data = content.get("data") or {}
    return sum(len(v) if isinstance(v, str) else len(json.dumps(v)) for k, v in data.items() if k != wire.MIME) + \
        sum(len(str(x)) for x in content.get("traceback", []))


@dataclass
class Run:
    """What one execute request did."""

    outputs: list = field(default_factory=list)
    status: str = "ok"              # ok, error, interrupted, lost
    error: dict | None = None
    cpu_s: float = 0.0
    lost: str = ""                  # why the kernel is gone (died, ignored the interrupt)
    cut: bool = False               # output was left out (over the cap)


class Kernel:
    """A student's kernel, driven with jupyter_client; killed with everything it started.

    With ``sandbox`` set (a :class:`kr5lib.sandbox.Slot`) the kernel runs in the sandbox of
    :mod:`kr5lib.sandbox`: only its folder writable, kr5lib's copy and the meshes read-only."""

    def __init__(self, tmp: Path, env: dict, token: str | None, sandbox=None, limits=None, lib=None):
        self.tmp, self.env, self.token = tmp, env, token
        self.sandbox, self.limits, self.lib = sandbox, limits, lib
        self.km = self.kc = None
        self.pid = None             # the process jupyter_client started (bwrap, in the sandbox)
        self.inner = None           # the kernel itself (in the sandbox: the child of bwrap's init, pid 1 there)
        self.monitor = None         # disconnections of the output channel (a message too large)
        self.seen: set[int] = set()
        self._proc = None           # psutil's view of self.pid, and of the processes below it
        self._kids: list = []
        self._scanned = -1e9
        self._log_seen = 0          # bytes of kernel.log read by _output_failed

    def _manager(self):
        from jupyter_client import KernelManager
        kernel = self

        class Sandboxed(KernelManager):
            def format_kernel_cmd(self, extra_arguments=None):
                argv = super().format_kernel_cmd(extra_arguments)
                if kernel.sandbox is None:
                    return argv
                return _sandboxed(argv, kernel.tmp, kernel.sandbox, kernel.limits, kernel.lib)

        # IPC sockets in the notebook's own folder: no TCP port another kernel could reach, no warning
        return Sandboxed(kernel_name="python3", connection_file=str(self.tmp / "kernel.json"),
                         transport="ipc", ip=str(self.tmp / "ipc"))

    def start(self) -> None:
        self.km = self._manager()
        self.km.write_connection_file()
        if self.sandbox is not None:
            self.sandbox.own(self.tmp / "kernel.json")
        log = open(self.tmp / "kernel.log", "wb")
        try:
            with _KERNEL_LOCK:          # a clean-up running meanwhile must not take the new kernel for an orphan
                self.km.start_kernel(env=self.env, cwd=str(self.tmp / "work"), stdout=log, stderr=log,
                                     stdin=subprocess.DEVNULL)
                self.pid = self.km.provisioner.process.pid
                _KERNEL_PIDS.add(self.pid)
        finally:
            log.close()
        if os.getsid(self.pid) != self.pid:
            self.kill()
            raise RuntimeError("the kernel did not start in a session of its own")
        self.kc = self.km.blocking_client()
        self.kc.context = _capped_context()
        self.kc.start_channels()
        import zmq
        # zmq drops a message over MAX_MESSAGE_BYTES by closing the connection (and connects again):
        # the monitor tells when, so that the output is noted as cut
        self.monitor = self.kc.iopub_channel.socket.get_monitor_socket(zmq.EVENT_DISCONNECTED)
        try:
            self.kc.wait_for_ready(timeout=60)
        except RuntimeError as e:
            tail = (self.tmp / "kernel.log").read_bytes()[-400:].decode("utf-8", "replace").strip()
            raise core.KernelLost(f"the kernel did not start ({e})" + (f": {tail}" if tail else "")) from None
        self.inner = self.pid if self.sandbox is None else _inner_pid(self.pid)
        # The kernel has read its key: without the file no other notebook's code can sign messages to it.
        Path(self.km.connection_file).unlink(missing_ok=True)

    def interrupt(self) -> None:
        """SIGINT to the kernel itself (in the sandbox not to bwrap, which would end on it)."""
        if self.sandbox is None:
            self.km.interrupt_kernel()
        elif self.inner is not None:
            try:
                os.kill(self.inner, signal.SIGINT)
            except OSError:
                pass

    #: Seconds between two searches for the processes a kernel started (a search reads every
    #: process of the machine: done at each poll, it was most of a check's time).
    RESCAN_S = 1.0

    def _cpu(self) -> float:
        """CPU seconds of the kernel and every process it started (those found at the last search)."""
        import psutil
        now = time.monotonic()
        try:
            if self._proc is None or self._proc.pid != self.pid:
                self._proc, self._kids, self._scanned = psutil.Process(self.pid), [], -1e9
            if now - self._scanned > self.RESCAN_S:
                self._kids = self._proc.children(recursive=True)
                self._scanned = now
                self.seen.update(k.pid for k in self._kids)
            t = self._proc.cpu_times()
            return t.user + t.system + t.children_user + t.children_system + sum(_safe_cpu(k) for k in self._kids)
        except psutil.Error:
            return 0.0

    def execute(self, code: str, cpu_limit_s: float, wall_limit_s: float) -> Run:
        """Run ``code``; interrupt it once it used ``cpu_limit_s`` of CPU or ``wall_limit_s`` of wall time."""
        run = Run()
        msg_id = self.kc.execute(code, store_history=False, allow_stdin=False, stop_on_error=False)
        t0, c0 = time.monotonic(), self._cpu()
        interrupted_at = replied_at = None
        next_poll = 0.0
        kept = 0
        while True:
            try:
                msg = self.kc.get_iopub_msg(timeout=0.05)
            except queue.Empty:
                msg = None
            if msg is not None and msg.get("parent_header", {}).get("msg_id") == msg_id:
                kind, content = msg["msg_type"], msg["content"]
                if kind == "status" and content.get("execution_state") == "idle":
                    break
                if kind in ("stream", "display_data", "execute_result", "error"):
                    out = dict(content, output_type=kind)
                    out.pop("transient", None)
                    if kind == "error":
                        run.status = "error" if interrupted_at is None else "interrupted"
                        run.error = {"ename": str(content.get("ename", ""))[:200],
                                     "evalue": str(content.get("evalue", ""))[:2000],
                                     "traceback": [str(x)[:2000] for x in content.get("traceback", [])[:50]]}
                    reply = kind == "display_data" and wire.MIME in (content.get("data") or {})
                    size = _size(content)
                    if kind == "stream" and _tells_output_failed(str(content.get("text", ""))):
                        run.cut = True      # the kernel's own report of it came back as the cell's stderr
                    if reply or (kept + size <= MAX_OUTPUT_CHARS and len(run.outputs) < 200):
                        run.outputs.append(out)
                        kept += 0 if reply else size
                    else:
                        run.cut = True
                    del out, content
                msg = None
                continue
            msg = None
            now = time.monotonic()
            if self.monitor is not None and self.monitor.poll(0):
                while self.monitor.poll(0):
                    self.monitor.recv_multipart()
                run.cut = True
            if replied_at is None:
                try:
                    while True:
                        rep = self.kc.get_shell_msg(timeout=0)
                        if rep.get("parent_header", {}).get("msg_id") == msg_id:
                            replied_at = now
                except queue.Empty:
                    pass
            elif now - replied_at > 1.0:
                run.cut = True          # the idle message was lost with a message too large to take
                break
            if now < next_poll:
                continue
            next_poll = now + 0.1
            run.cpu_s = self._cpu() - c0
            if not self.km.is_alive():
                run.status, run.lost = "lost", "the kernel died (a crash, or os._exit)"
                return run
            if interrupted_at is None and (run.cpu_s > cpu_limit_s or now - t0 > wall_limit_s):
                self.interrupt()
                interrupted_at = now
                run.status = "interrupted"
            elif interrupted_at is not None and now - interrupted_at > _GRACE_S:
                run.status, run.lost = "lost", "the kernel did not stop when interrupted"
                return run
        run.cpu_s = self._cpu() - c0
        if interrupted_at is not None:
            run.status = "interrupted"
        if self._output_failed():
            run.cut = True
        return run

    def _output_failed(self) -> bool:
        """Whether the kernel's log tells, since the last look, that output could not be sent: a
        single message so large that the kernel ran out of memory packing it (a 500 MB print), which
        the grader never receives."""
        log = self.tmp / "kernel.log"
        try:
            size = log.stat().st_size
            if size <= self._log_seen:
                return False
            with open(log, "rb") as f:
                f.seek(max(self._log_seen, size - 65536))
                new = f.read(65536)
            self._log_seen = size
        except OSError:
            return False
        return _tells_output_failed(new.decode("utf-8", "replace"))

    def kill(self) -> None:
        """Stop the kernel, its process group and session, and every process it started."""
        import psutil
        pid = self.pid
        if pid is None:
            return
        if self.sandbox is not None:
            self._kill_sandbox()
            return
        try:
            self.seen.update(k.pid for k in psutil.Process(pid).children(recursive=True))
        except psutil.Error:
            pass
        try:
            pgid = os.getpgid(pid)
        except OSError:
            pgid = None
        try:
            sid = os.getsid(pid)
        except OSError:
            sid = None
        self._close_channels()
        try:
            self.km.shutdown_kernel(now=True)
        except Exception:
            pass
        if pgid and pgid != os.getpgid(0):
            try:
                os.killpg(pgid, signal.SIGKILL)
            except OSError:
                pass
        with _KERNEL_LOCK:
            _KERNEL_PIDS.discard(pid)
            others = set(_KERNEL_PIDS)
            me = os.getpid()
            user = psutil.Process(me).username()
            orphans = []
            for p in psutil.process_iter(["pid"]):
                if p.pid == me or p.pid in others:
                    continue
                try:
                    mine = p.pid in self.seen or (sid and sid != os.getsid(0) and os.getsid(p.pid) == sid)
                    if not mine and (p.ppid() == me or p.username() == user):
                        try:
                            mine = p.environ().get("KR5_GRADE_RUN") == self.token
                        except psutil.Error:
                            mine = False
                    if not mine and _SUBREAPER and p.ppid() == me:
                        mine = True                     # an orphan of a kernel, handed to the grader
                    if mine:
                        if p.ppid() == me:
                            orphans.append(p)
                        p.kill()
                except (psutil.Error, OSError):
                    continue
        for p in orphans:               # the grader's own children now: collect them, leave no zombie
            try:
                p.wait(timeout=2)
            except (psutil.Error, OSError):
                pass
        try:
            self.km.cleanup_resources()
        except Exception:
            pass
        self.pid = None

    def _close_channels(self) -> None:
        if self.kc is not None:
            if self.monitor is not None:
                try:
                    self.kc.iopub_channel.socket.disable_monitor()
                except Exception:
                    pass
                self.monitor.close(linger=0)
                self.monitor = None
            self.kc.stop_channels()

    def _kill_sandbox(self) -> None:
        """Killing the kernel ends bwrap's init (pid 1 of the PID namespace, which lives as long as the
        kernel), and with it every process of the namespace. bwrap's init, not the kernel, is pid 1 so
        that it dies with bwrap (--die-with-parent): a kernel under another uid would not get that
        signal from bwrap, which has dropped its capabilities, and would outlive a grader killed outright."""
        if self.inner is not None:
            try:
                os.kill(self.inner, signal.SIGKILL)
            except OSError:
                pass
        self._close_channels()
        try:
            self.km.shutdown_kernel(now=True)
        except Exception:
            pass
        try:
            self.km.cleanup_resources()
        except Exception:
            pass
        with _KERNEL_LOCK:
            _KERNEL_PIDS.discard(self.pid)
        self.pid = self.inner = None


def _tells_output_failed(text: str) -> bool:
    """Whether a kernel's report (its log, or its stderr while a cell ran: which one takes it
    depends on when the kernel's output thread failed) says that output could not be packed."""
    return "MemoryError" in text and "iostream" in text


def _sandboxed(argv: list, tmp: Path, slot, limits, lib: Path | None = None) -> list:
    """A kernel's command line in the sandbox: its folder ``tmp`` writable, kr5lib (``lib``, bound
    at ``tmp/lib``; by default the copy in ``tmp/lib``) and the course's meshes read-only."""
    meshes = (_ROOT / "meshes").resolve()
    return sandbox.command(argv, tmp, slot, limits, readonly=((lib or tmp / "lib", tmp / "lib"),
                                                              *([meshes] if meshes.is_dir() else [])))


def _inner_pid(pid: int) -> int | None:
    """The kernel itself below ``pid`` (bwrap): the first process under bwrap's init that is no bwrap."""
    import psutil
    try:
        kids = [k for k in psutil.Process(pid).children(recursive=True) if k.name() != "bwrap"]
        return kids[0].pid if kids else None
    except psutil.Error:
        return None


def _safe_cpu(p) -> float:
    try:
        t = p.cpu_times()
        return t.user + t.system
    except Exception:
        return 0.0


_SUBREAPER = False


def _become_subreaper() -> None:
    """On Linux, orphans of the kernels become children of the grader, so it can find and stop
    them (only in the grade command's own process: then its only children are kernels)."""
    global _SUBREAPER
    try:
        import ctypes
        _SUBREAPER = ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0) == 0   # PR_SET_CHILD_SUBREAPER
    except Exception:
        _SUBREAPER = False


# --- grading one notebook ------------------------------------------------------------------------------

@dataclass
class Options:
    timeout_s: float = DEFAULT_TIMEOUT_S
    task_time_s: float = DEFAULT_TASK_TIME_S
    cell_time_s: float = DEFAULT_CELL_TIME_S
    unsafe: bool = False            # kernels run without the sandbox (and every result says so)
    memory_bytes: int = sandbox.DEFAULT_MEMORY_BYTES
    student_from: str = "auto"      # see student_of


class Session:
    """A notebook running in a kernel that can be restarted and run again up to where it got."""

    def __init__(self, tmp: Path, cells: list, opts: Options, deadline: float, lib: Path | None = None):
        self.tmp, self.cells, self.opts, self.deadline, self.lib = tmp, cells, opts, deadline, lib
        self.token = secrets.token_hex(8) if opts.unsafe else None
        self.env = kernel_env(tmp, self.token)
        (tmp / "work").mkdir(exist_ok=True)
        self.slot = self.limits = None
        if not opts.unsafe:
            self.slot = sandbox.Slot()
            self.limits = sandbox.Limits(memory_bytes=opts.memory_bytes,
                                         cpu_s=int(opts.timeout_s + 60))
            self.slot.own(tmp, *[p for p in tmp.rglob("*") if p.is_dir() and "lib" not in p.relative_to(tmp).parts])
        self.kernel = None
        self.skip: set[int] = set()          # cells that killed or hung the kernel
        self.errors: list[dict] = []
        self.lost: list[dict] = []
        self.stopped: list[dict] = []        # cells interrupted for time
        self.outputs: dict[int, list] = {}
        self.cut: list[int] = []             # cells whose output was not all kept
        self.restarts = 0

    def left(self) -> float:
        return self.deadline - time.monotonic()

    def run_cells(self) -> None:
        """Start a kernel and run every code cell but the skipped; a kernel lost in a cell is
        restarted without that cell (up to MAX_RESTARTS times)."""
        while True:
            self.close()
            self.kernel = Kernel(self.tmp, self.env, self.token, self.slot, self.limits, self.lib)
            self.kernel.start()
            errors, again = [], False
            for i, cell in enumerate(self.cells):
                if cell.cell_type != "code" or i in self.skip or not cell.source.strip():
                    continue
                if self.left() <= 0:
                    raise TimeoutError(f"the notebook ran out of its {self.opts.timeout_s:g} s while cell {i + 1} ran")
                run = self.kernel.execute(_without_checks(cell.source), self.opts.cell_time_s,
                                          min(3 * self.opts.cell_time_s, max(self.left(), 1)))
                self.outputs.setdefault(i, run.outputs)
                if run.cut and i + 1 not in self.cut:
                    self.cut.append(i + 1)
                if run.status == "lost":
                    self.skip.add(i)
                    self.lost.append({"cell": i + 1, "ename": "KernelLost", "evalue": run.lost})
                    again = True
                    break
                if run.status == "interrupted":
                    self.skip.add(i)            # a run after a restart leaves it out
                    self.stopped.append({"cell": i + 1, "ename": "TimeoutError",
                                         "evalue": f"interrupted after {self.opts.cell_time_s:g} s of CPU time"})
                elif run.status == "error":
                    errors.append(_cell_error(i, run.error))
            if not again:
                self.errors = errors
                return
            self.restarts += 1
            if self.restarts > MAX_RESTARTS:
                self.errors = errors
                raise core.KernelLost(f"the kernel was lost {self.restarts} times")

    def close(self, last: bool = False) -> None:
        if self.kernel is not None:
            self.kernel.kill()
            self.kernel = None
        if last and self.slot is not None:
            self.slot.release()


def _without_checks(source: str) -> str:
    """A cell as the grader runs it: each ``grading.check(...)`` line becomes ``pass`` (the grader
    checks every task itself, and the kernel is not told it is being graded)."""
    return _CHECK_LINE.sub(lambda m: m.group(0)[: len(m.group(0)) - len(m.group(0).lstrip())] + "pass", source)


def _cell_error(i: int, err: dict) -> dict:
    ename, evalue = err.get("ename", ""), _first_line(err.get("evalue", ""))
    evalue = re.sub(r" \([^()]*\.py, line \d+\)$", "", evalue)        # the cell's temporary file name
    out = {"cell": i + 1, "ename": ename, "evalue": evalue}
    if ename in ("SyntaxError", "IndentationError", "TabError"):
        text = _strip_ansi("\n".join(err.get("traceback", [])))
        lines = re.findall(r"line (\d+)", text)
        if lines:
            out["line"] = int(lines[-1])
    return out


def _strip_ansi(s: str) -> str:
    return re.sub(r"\x1b\[[0-9;]*m", "", s)


class Proxy:
    """The student's function as a checker sees it: each call runs in the kernel on plain data."""

    def __init__(self, session: Session, expression: str, limit_s: float, why_missing: str, forbid: tuple = ()):
        self.session, self.expression, self.limit_s = session, expression, limit_s
        self.forbid = tuple(forbid)
        self.why_missing = why_missing
        self.used_s = self.wall_s = 0.0
        self.lost = False

    def __call__(self, *args, **kwargs):
        kernel = self.session.kernel
        if kernel is None:
            raise core.KernelLost("the kernel is gone")
        code = (f"__import__('kr5lib.grading.wire', fromlist=['serve']).serve("
                f"{self.expression!r}, {wire.dumps(args)!r}, {wire.dumps(dict(kwargs))!r}, {self.forbid!r})")
        left = self.limit_s - self.used_s
        t0 = time.monotonic()
        run = kernel.execute(code, max(left, 0.05), max(3 * left, 10.0))
        self.used_s += max(run.cpu_s, 0.0)
        self.wall_s += time.monotonic() - t0
        if run.status == "lost":
            self.lost = True
            if run.lost.startswith("the kernel did not stop"):
                raise core.TooSlow(self.limit_s, self.used_s, self.wall_s)
            raise core.KernelLost(run.lost)
        reply = None
        for out in run.outputs:
            data = out.get("data") or {}
            if out["output_type"] == "display_data" and wire.MIME in data:
                reply = data[wire.MIME]
        if run.status == "interrupted" or (isinstance(reply, dict) and reply.get("raised") == "KeyboardInterrupt"
                                           and self.used_s >= self.limit_s):
            raise core.TooSlow(self.limit_s, self.used_s, self.wall_s)
        if not isinstance(reply, dict):
            raise core.Mismatch(f"no value came back from {self.expression}: the notebook changed how the "
                                "kernel hands values back")
        if "missing" in reply:
            raise core.Mismatch(f"{self.expression} is not defined once the notebook has run{self.why_missing}")
        if "raised" in reply:
            raise _student_exception(reply)
        try:
            return wire._decode(reply.get("value"))
        except (wire.WireError, TypeError, ValueError) as e:
            raise core.Mismatch(f"the value {self.expression} returned could not be read: {e}") from None


def _student_exception(reply: dict) -> BaseException:
    import builtins
    name = str(reply.get("raised", "Exception"))
    base = Exception
    module = str(reply.get("module", ""))
    candidate = None
    if module.startswith("kr5lib.") and module in sys.modules:
        candidate = getattr(sys.modules[module], name, None)
    if candidate is None:
        for b in reply.get("bases", []):
            candidate = getattr(builtins, str(b), None)
            if isinstance(candidate, type) and issubclass(candidate, Exception):
                break
            candidate = None
    if isinstance(candidate, type) and issubclass(candidate, Exception) and not issubclass(candidate, core.Mismatch):
        base = candidate
    try:
        cls = type(name, (base, core.StudentRaised), {"type_name": name})
    except TypeError:
        cls = type(name, (core.StudentRaised,), {"type_name": name})
    e = cls(str(reply.get("message", "")))
    e.where = str(reply.get("where", ""))
    return e


def _why_missing(errors: list[dict], lost: list[dict]) -> str:
    syn = [e for e in errors if e["ename"] in ("SyntaxError", "IndentationError", "TabError")]
    if syn:
        e = syn[0]
        at = f", line {e['line']}" if "line" in e else ""
        return f": cell {e['cell']} has a syntax error{at}: {e['evalue']}"
    if lost:
        return f": cell {lost[0]['cell']} was skipped ({lost[0]['evalue']})"
    if errors:
        e = errors[0]
        return f" (cell {e['cell']} raised {e['ename']}: {e['evalue']})"
    return ""


def grade_one(sub: Submission, masters: dict, lib: Library, opts: Options, save_dir=None,
              saved_names: set | None = None) -> dict:
    import nbformat
    t0 = time.monotonic()
    out = {"notebook": sub.path, "student": None, "chapter": None, "score": 0, "max": 0, "tasks": [],
           "errors": [], "notes": [], "reason": None, "seconds": 0.0, "unsafe": opts.unsafe}
    if opts.unsafe:
        out["notes"].append(UNSAFE_NOTE)
    out["notes"] += sub.notes
    out["sha256"] = sub.sha256
    key = f"{id(out)}:{sub.path}"
    if opts.unsafe:                 # in the sandbox no kernel sees kr5lib's installed files
        lib.begin(key)
    try:
        if sub.data is None:
            raise Unreadable(sub.error)
        try:
            nb = nbformat.reads(sub.data.decode("utf-8"), as_version=4)
        except Exception as e:
            raise Unreadable(f"cannot read the notebook: {type(e).__name__}: {_first_line(e)}") from None
        chapter, notes = chapter_of(nb, Path(sub.path).name)
        out["notes"] += notes
        master = masters.get(chapter)
        out["student"], who = student_of(sub.path, master[0] if master else None, opts.student_from)
        out["notes"] += who
        if chapter is None or chapter not in lib.chapters:
            raise Unreadable("no graded task found: neither its metadata, its check cells nor its file name "
                             "name a chapter with tasks" if chapter is None else f"chapter {chapter} has no graded tasks")
        out["chapter"] = chapter
        tasks = core.tasks_of(chapter)
        out["max"] = sum(t.points for t in tasks)
        if master is not None:
            out["notes"] += restore_locked(nb, master[1])
            exprs = {tid: e for _, tid, e in _check_calls(master[1])}
        else:
            out["notes"].append(f"no master copy of chapter {chapter}: the check cells are taken as handed in")
            exprs = {tid: e for _, tid, e in _check_calls(nb) if e.isidentifier()}
        rows = _grade_in_kernel(nb, tasks, exprs, opts, out, lib)
    except Unreadable as e:
        out["reason"] = str(e)
        rows = [core.Result(t.id, t.title, 0, t.points, core.NOT_CHECKED, str(e))
                for t in (core.tasks_of(out["chapter"]) if out["chapter"] else [])]
        nb = None
    except Exception as e:
        out["reason"] = f"the grader failed on it: {type(e).__name__}: {_first_line(e)}"
        rows, nb = [], None
    finally:
        changed, alone = lib.end(key) if opts.unsafe else ([], True)
        if changed and alone:
            out["notes"].append("changed kr5lib's installed files (restored): " + ", ".join(changed[:5]))
        elif changed:
            out["notes"].append("kr5lib's installed files were changed while this notebook was graded beside others "
                                "(restored; any of them may have done it): " + ", ".join(changed[:5]))
    out["tasks"] = [vars(r) for r in rows]
    out["score"] = sum(r.points for r in rows)
    if save_dir is not None and nb is not None:
        out["executed"] = _save(nb, out, Path(save_dir), saved_names if saved_names is not None else set())
    out["seconds"] = round(time.monotonic() - t0, 2)
    return out


def _grade_in_kernel(nb, tasks, exprs, opts: Options, out: dict, lib: Library) -> list:
    rows = []
    with tempfile.TemporaryDirectory(prefix=_tmp_prefix("grade")) as tmp:
        tmp = Path(tmp)
        try:
            if opts.unsafe:             # the kernel could write to it: a copy of its own
                lib.copy_to(tmp / "lib")
            else:
                (tmp / "lib").mkdir()
            session = Session(tmp, nb.cells, opts, time.monotonic() + opts.timeout_s,
                              None if opts.unsafe else lib.compiled())
            try:
                reason = None
                try:
                    session.run_cells()
                except (TimeoutError, core.KernelLost) as e:
                    reason = str(e)
                out["errors"] = sorted(session.errors + session.stopped, key=lambda e: e["cell"]) + session.lost
                for t in tasks:
                    expr = exprs.get(t.id)
                    if reason is not None:
                        rows.append(core.Result(t.id, t.title, 0, t.points, core.NOT_CHECKED, reason))
                        continue
                    if expr is None:
                        rows.append(core.Result(t.id, t.title, 0, t.points, core.NOT_CHECKED,
                                                "the master copy has no check cell for this task"))
                        continue
                    proxy = Proxy(session, expr, opts.task_time_s, _why_missing(session.errors, session.lost), t.forbid)
                    try:
                        r = core._run(t, proxy)
                    except core.KernelLost as e:
                        r = core.Result(t.id, t.title, 0, t.points, core.NOT_YET,
                                        f"{e} while your function was checked")
                        proxy.lost = True
                    rows.append(r)
                    if proxy.lost:
                        session.lost.append({"cell": None, "ename": "KernelLost", "evalue": f"while {t.id} was checked"})
                        session.restarts += 1
                        try:
                            if session.restarts > MAX_RESTARTS:
                                raise core.KernelLost(f"the kernel was lost {session.restarts} times")
                            if session.left() <= 0:
                                raise TimeoutError(f"the notebook ran out of its {opts.timeout_s:g} s")
                            session.run_cells()
                        except (TimeoutError, core.KernelLost) as e:
                            reason = f"not checked: {e}"
                    if session.left() <= 0 and reason is None:
                        reason = f"not checked: the notebook ran out of its {opts.timeout_s:g} s"
                out["errors"] = sorted(session.errors + session.stopped, key=lambda e: e["cell"]) + session.lost
                if session.cut:
                    out["notes"].append(f"output cut: cell(s) {', '.join(map(str, session.cut))} printed more than "
                                        f"the {MAX_OUTPUT_CHARS:,} characters the grader keeps of a notebook (or a "
                                        f"message over {MAX_MESSAGE_BYTES // 2**20} MB, or one too large for the "
                                        "kernel to send); the rest was not kept")
                for i, outs in session.outputs.items():
                    nb.cells[i].outputs = [_as_output(o) for o in outs]
                _annotate(nb, rows)
            finally:
                session.close(last=True) if "session" in locals() else None
        finally:
            _make_writable(tmp)
    return rows


_LIBRARY: Library | None = None


def _lib() -> Library:
    global _LIBRARY
    if _LIBRARY is None:
        _LIBRARY = Library()
    return _LIBRARY


_STALE = re.compile(r"^kr5-(grade|lib|judge|autograde)-(\d+)-(\d+)-")


def _started(pid: int) -> int:
    """When process ``pid`` started (hundredths of a second since the epoch)."""
    import psutil
    return int(psutil.Process(pid).create_time() * 100)


def _tmp_prefix(kind: str) -> str:
    """The name's start of a folder the grader makes in the temp folder: its kind, and the grader's
    pid and start time, so that a later grader can tell the folder of one killed outright (whose
    clean-up never ran) and remove it (:func:`sweep_stale`)."""
    return f"kr5-{kind}-{os.getpid()}-{_started(os.getpid())}-"


def sweep_stale(folder=None) -> list[str]:
    """Remove the folders (:func:`_tmp_prefix`) that graders no longer running left in ``folder``
    (the temp folder); returns them. A folder of a grader still running is left alone."""
    import psutil
    folder = folder or tempfile.gettempdir()
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        m = _STALE.match(entry.name)
        if not m or not entry.is_dir(follow_symlinks=False):
            continue
        try:
            alive = _started(int(m.group(2))) == int(m.group(3))
        except (psutil.Error, ValueError):
            alive = False
        if not alive:
            _make_writable(Path(entry.path))
            shutil.rmtree(entry.path, ignore_errors=True)
            removed.append(entry.path)
    return removed


def _make_writable(tmp: Path) -> None:
    for p in [tmp, *tmp.rglob("*")]:
        try:
            if not p.is_symlink():
                p.chmod(0o700 if p.is_dir() else 0o600)
        except OSError:
            pass


def _as_output(o: dict):
    import nbformat
    kind = o["output_type"]
    if kind == "stream":
        return nbformat.v4.new_output("stream", name=o.get("name", "stdout"), text=str(o.get("text", ""))[:100_000])
    if kind == "error":
        return nbformat.v4.new_output("error", ename=o.get("ename", ""), evalue=o.get("evalue", ""),
                                      traceback=o.get("traceback", []))
    data = {k: v for k, v in (o.get("data") or {}).items() if k != wire.MIME}
    if kind == "execute_result":
        return nbformat.v4.new_output("execute_result", data=data, execution_count=o.get("execution_count"))
    return nbformat.v4.new_output("display_data", data=data, metadata=o.get("metadata") or {})


def _annotate(nb, rows) -> None:
    """Write the grader's verdict under each check cell of the executed copy."""
    import nbformat
    verdict = {r.task: r for r in rows}
    for c in nb.cells:
        if c.cell_type != "code":
            continue
        lines = [verdict[tid].line() for tid in re.findall(r"""check\(\s*["'](\d\d\.\w+)""", c.source) if tid in verdict]
        if lines:
            c.outputs = [nbformat.v4.new_output("stream", name="stdout", text="\n".join(lines) + "\n")]


_SAVE_LOCK = threading.Lock()


def _save(nb, out: dict, folder: Path, taken: set) -> str:
    import nbformat
    stem = Path(out["notebook"]).stem
    student = out.get("student") or ""
    base = stem if not student or student in stem else f"{student}__{stem}"
    base = re.sub(r"[^A-Za-z0-9_.\-]+", "_", base)
    with _SAVE_LOCK:
        name, n = f"{base}.ipynb", 1
        while name in taken or (folder / name).exists():
            n += 1
            name = f"{base}-{n}.ipynb"
        taken.add(name)
        folder.mkdir(parents=True, exist_ok=True)
        nbformat.write(nb, folder / name)
    return str(folder / name)


# --- the class ------------------------------------------------------------------------------------------

def grade_paths(paths, masters_dir=None, opts: Options | None = None, jobs: int = 1, save_dir=None,
                progress=None, graded_before: dict | None = None) -> list[dict]:
    """Grade the notebooks at ``paths`` (all read before the first runs); one dict each, in order.

    ``progress(i, n, result)`` is called as soon as each result is known; ``graded_before``
    ({(path, sha256): result}, see :class:`Record`) holds results kept from an earlier run of
    the same files, which are not graded again."""
    opts = opts or Options()
    if not opts.unsafe:
        why = sandbox.missing()
        if why:
            raise SandboxMissing(f"cannot grade in the sandbox: {why}. Install bubblewrap and util-linux "
                                 "(make install names the system step), or give --unsafe to grade without it "
                                 "(every result is then marked unsafe)")
    sweep_stale()                   # what a grader killed outright (SIGKILL) left
    subs = read_all(paths, masters_dir)
    lib = _lib()
    masters = read_masters(masters_dir if masters_dir is not None else _ROOT / "solutions")
    core._SECRET = secrets.randbits(63)
    core._ISOLATE = functools.partial(_isolated, lib, opts)
    taken: set = set()
    results: list = [None] * len(subs)
    done = [0]
    lock = threading.Lock()

    def one(i):
        try:
            r = (graded_before or {}).get((subs[i].path, subs[i].sha256)) if subs[i].sha256 else None
            r = r if r is not None else grade_one(subs[i], masters, lib, opts, save_dir, taken)
        except Exception as e:      # the grader goes on with the next notebook, whatever happened
            r = {"notebook": subs[i].path, "student": None, "chapter": None, "score": 0, "max": 0, "tasks": [],
                 "errors": [], "notes": [UNSAFE_NOTE] if opts.unsafe else [], "seconds": 0.0, "unsafe": opts.unsafe,
                 "reason": f"the grader failed on it: {type(e).__name__}: {_first_line(e)}"}
        results[i] = r
        with lock:
            done[0] += 1
            if progress:
                progress(done[0], len(subs), r)

    try:
        if jobs <= 1:
            for i in range(len(subs)):
                one(i)
        else:
            with ThreadPoolExecutor(max_workers=jobs) as pool:
                list(pool.map(one, range(len(subs))))
    finally:
        core._SECRET = None
        core._ISOLATE = None
        lib.drop_compiled()
    return results


#: Memory of a checker's subprocess (see :func:`_isolated`).
JUDGE_MEMORY_BYTES = 2**30


def _isolated(lib: Library, opts: Options, module: str, name: str, args: tuple):
    """Run ``module.name(*args)`` in a subprocess of its own (in the sandbox unless --unsafe), with
    kr5lib as read when grading started, ``opts.task_time_s`` of CPU time and a memory limit."""
    limit = max(opts.task_time_s, 1.0)
    with tempfile.TemporaryDirectory(prefix=_tmp_prefix("judge")) as tmp:
        tmp = Path(tmp)
        (tmp / "home").mkdir()
        argv = [sys.executable, "-c", "from kr5lib.grading.wire import judge_main; judge_main()"]
        slot = None
        if opts.unsafe:
            lib.copy_to(tmp / "lib")
        else:
            (tmp / "lib").mkdir()
            slot = sandbox.Slot()
            slot.own(tmp, tmp / "home")
            argv = _sandboxed(argv, tmp, slot, sandbox.Limits(memory_bytes=JUDGE_MEMORY_BYTES, processes=16,
                                                             cpu_s=int(limit + 1)), lib.compiled())
        env = {"PATH": os.environ.get("PATH", "/usr/bin:/bin"), "PYTHONPATH": str(tmp / "lib"),
               "HOME": str(tmp / "home"), "MPLBACKEND": "Agg", "OPENBLAS_NUM_THREADS": "1", "LANG": "C.UTF-8"}
        t0 = time.monotonic()
        try:
            p = subprocess.run(argv, input=wire.dumps([module, name, list(args), True]), capture_output=True,
                               text=True, timeout=3 * limit + 5, env=env, cwd=str(tmp), start_new_session=True)
        except subprocess.TimeoutExpired:
            p = None
        finally:
            if slot is not None:
                slot.release()
            _make_writable(tmp)
    wall = time.monotonic() - t0
    if p is None or p.returncode in (-signal.SIGXCPU, -signal.SIGKILL) or (p.returncode and wall >= limit):
        raise core.Mismatch(f"too slow: checking what your function returned took longer than the {limit:g} s "
                            "of CPU time a check may use (a loop that runs too long?)")
    try:
        reply = json.loads(p.stdout[: wire.MAX_BYTES])
    except ValueError:
        tail = (p.stderr.strip().splitlines() or ["no message"])[-1][:300]
        raise core.Mismatch(f"what your function returned could not be checked: the check ended ({tail})") from None
    if "mismatch" in reply:
        raise core.Mismatch(reply["mismatch"])
    if "error" in reply:
        raise core.Mismatch(f"what your function returned could not be checked: {reply['error']}")
    return wire._decode(reply.get("value"))


# --- nbgrader's autograde in the same sandbox -----------------------------------------------------------

#: What a kernel under nbgrader's autograde may take of its notebook's folder into its own copy.
MAX_FOLDER_BYTES = 100 * 2**20


def _copy_folder(src: Path, dest: Path, limit: int = MAX_FOLDER_BYTES) -> None:
    """The regular files of ``src`` (and its subfolders) copied into ``dest``, at most ``limit``
    bytes in all; links, FIFOs and devices are left out, never followed nor read."""
    left = limit
    for here, dirs, names in os.walk(src, followlinks=False):
        rel = Path(here).relative_to(src)
        (dest / rel).mkdir(parents=True, exist_ok=True)
        for name in sorted(names):
            try:
                data = _read_regular(os.path.join(here, name))
            except (Unreadable, OSError):
                continue
            if len(data) > left:
                return
            left -= len(data)
            (dest / rel / name).write_bytes(data)


def _autograde_classes():
    """The kernel manager and the Execute preprocessor that start nbgrader's kernels in the sandbox
    (made on first use: they subclass jupyter_client's and nbgrader's classes)."""
    from jupyter_client.manager import AsyncKernelManager, KernelManager
    from nbgrader.preprocessors import Execute

    class SandboxedKernelManager(AsyncKernelManager):
        """An nbclient kernel in the sandbox of :mod:`kr5lib.sandbox`, as the grade command starts
        its kernels: a folder of its own (IPC sockets, no TCP port; a home and temp folder; a copy of
        the notebook's folder as its working folder, so that what it writes goes nowhere; a fresh
        read-only copy of kr5lib first on its path), the environment of :func:`kernel_env` plus
        nbgrader's NBGRADER_EXECUTION, and everything removed when nbclient cleans up."""

        _folder = None
        _slot = None

        async def start_kernel(self, **kw):
            why = sandbox.missing()
            if why:
                raise RuntimeError(f"kr5lib: nbgrader's kernel cannot start in the sandbox: {why}. Install "
                                   "bubblewrap and util-linux, or call nbgrader_settings(c, sandbox=False) in "
                                   "nbgrader_config.py to run students' code without it")
            if self._folder is None:
                sweep_stale()
                tmp = self._folder = Path(tempfile.mkdtemp(prefix=_tmp_prefix("autograde")))
                os.chmod(tmp, 0o700)
                stamps: dict = {}
                files = _package_files(_PACKAGE_DIR, stamps)
                _write_library(tmp / "lib", files, _PACKAGE_DIR, _bytecode(_PACKAGE_DIR, files, stamps), stamps)
                _copy_folder(Path(kw.get("cwd") or os.getcwd()), tmp / "work")
                self._env = kernel_env(tmp, None)
                if os.environ.get(core.NBGRADER_ENV):
                    self._env[core.NBGRADER_ENV] = os.environ[core.NBGRADER_ENV]
                self._slot = sandbox.Slot()
                self._slot.own(tmp, *[p for p in tmp.rglob("*") if "lib" not in p.relative_to(tmp).parts])
                self.transport, self.ip = "ipc", str(tmp / "ipc")
                self.connection_file = str(tmp / "kernel.json")
            kw.update(env=dict(self._env), cwd=str(self._folder / "work"), stdin=subprocess.DEVNULL)
            await KernelManager._async_start_kernel(self, **kw)

        _async_start_kernel = start_kernel

        def write_connection_file(self, **kw):
            super().write_connection_file(**kw)
            if self._slot is not None:
                self._slot.own(Path(self.connection_file))

        def format_kernel_cmd(self, extra_arguments=None):
            return _sandboxed(super().format_kernel_cmd(extra_arguments), self._folder, self._slot, sandbox.Limits())

        async def _async_signal_kernel(self, signum: int) -> None:
            if signum == signal.SIGINT and self.has_kernel:     # to the kernel, not to bwrap (which would end)
                inner = _inner_pid(self.provisioner.process.pid)
                if inner is not None:
                    try:
                        os.kill(inner, signum)
                    except OSError:
                        pass
                return
            await KernelManager._async_signal_kernel(self, signum)

        async def cleanup_resources(self, restart: bool = False) -> None:
            await KernelManager._async_cleanup_resources(self, restart)
            if not restart and self._folder is not None:
                if self._slot is not None:
                    self._slot.release()
                _make_writable(self._folder)
                shutil.rmtree(self._folder, ignore_errors=True)
                self._folder = None

        _async_cleanup_resources = cleanup_resources

    class SandboxedExecute(Execute):
        """nbgrader's Execute preprocessor with its kernels in the sandbox (SandboxedKernelManager)."""

        def __init__(self, *args, **kwargs):
            kwargs["kernel_manager_class"] = SandboxedKernelManager
            super().__init__(*args, **kwargs)

    return SandboxedKernelManager, SandboxedExecute


def __getattr__(name):
    # ``kr5lib.grade.SandboxedExecute`` (what nbgrader_config.py names) made on first use
    if name in ("SandboxedKernelManager", "SandboxedExecute"):
        classes = dict(zip(("SandboxedKernelManager", "SandboxedExecute"), _autograde_classes()))
        globals().update(classes)
        return classes[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def format_report(r: dict) -> str:
    """One notebook's grade as a plain-text table."""
    rows = [core.Result(**t) for t in r["tasks"]]
    who = f" ({r['student']}, chapter {r['chapter']})" if r.get("student") and r.get("chapter") else ""
    lines = [f"{r['notebook']}{who}: {r['score']:g} / {r['max']} points ({r['seconds']:.1f} s)"]
    if r["reason"]:
        lines.append(f"  not graded: {r['reason']}")
    for n in r.get("notes", []):
        lines.append(f"  note: {n}")
    if rows:
        lines.append("  " + core.table(rows, r["score"], r["max"]).replace("\n", "\n  "))
    for e in r["errors"]:
        where = f"cell {e['cell']}" if e.get("cell") else "the kernel"
        line = f" (line {e['line']})" if e.get("line") else ""
        lines.append(f"  {where} raised {e['ename']}{line}: {e['evalue']}")
    return "\n".join(lines)


def check_output_path(path, what: str) -> str:
    """``path`` as a file the grader may write: refused when it is a folder, a symbolic link or
    anything but a regular file, or when its folder does not exist (raises ValueError)."""
    path = str(path)
    if os.path.islink(path):
        raise ValueError(f"{what} {path} is a symbolic link: the grader does not write through links")
    if os.path.isdir(path):
        raise ValueError(f"{what} {path} is a folder: give a file name")
    if os.path.lexists(path) and not os.path.isfile(path):
        raise ValueError(f"{what} {path} is not a regular file")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ValueError(f"{what} {path}: the folder {folder} does not exist")
    return path


def write_csv(results: list[dict], path) -> None:
    """The gradebook: file, student, chapter, score, max, note, then the points of every task.

    Written whole to a new file beside ``path`` and renamed over it, so that the gradebook on
    disk is always complete (never half-written), and never through a symbolic link."""
    path = check_output_path(path, "the gradebook")
    task_ids = []
    for r in results:
        for t in r["tasks"]:
            if t["task"] not in task_ids:
                task_ids.append(t["task"])
    task_ids.sort(key=lambda tid: (tid[:2], _order(tid)))
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".grades-", suffix=".csv", dir=folder)
    try:
        with os.fdopen(fd, "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(["file", "student", "chapter", "score", "max", "note", *task_ids])
            for r in results:
                pts = {t["task"]: t["points"] for t in r["tasks"]}
                note = "; ".join(([r["reason"]] if r["reason"] else []) + r.get("notes", []))
                w.writerow([r["notebook"], r.get("student") or "", r.get("chapter") or "", _num(r["score"]), r["max"],
                            note, *[_num(pts[t]) if t in pts else "" for t in task_ids]])
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class Record:
    """The run's results as JSON lines, one appended (in one write) as soon as each is known,
    so that a grader killed half-way loses only the notebooks it was grading; ``--resume``
    reads it back and skips every notebook whose file is unchanged."""

    def __init__(self, path):
        self.path = check_output_path(path, "the record")
        self.lock = threading.Lock()

    def load(self) -> dict:
        """{(notebook, sha256): result} of the lines written before (a cut last line is skipped)."""
        out = {}
        if not os.path.exists(self.path):
            return out
        with open(self.path, encoding="utf-8") as f:
            for line in f:
                try:
                    r = json.loads(line)
                except ValueError:
                    continue
                if isinstance(r, dict) and r.get("sha256") and not str(r.get("reason") or "").startswith("the grader"):
                    out[(r["notebook"], r["sha256"])] = r
        return out

    def append(self, r: dict) -> None:
        line = (json.dumps(r, ensure_ascii=False) + "\n").encode("utf-8")
        with self.lock:
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW, 0o644)
            try:
                os.write(fd, line)
                os.fsync(fd)
            finally:
                os.close(fd)


def to_gradebook(results: list[dict], url: str) -> list[str]:
    """Put the points of ``results`` into nbgrader's gradebook at ``url`` (``sqlite:///gradebook.db``),
    so that nbgrader's totals, feedback and export are this grader's, not autograde's (which a
    submission can forge): each task's points become the manual score of its check cell (nbgrader
    counts a manual score before the automatic one).

    Only results of notebooks in nbgrader's layout (``submitted/STUDENT/ASSIGNMENT/NOTEBOOK.ipynb``)
    whose submission nbgrader knows (``nbgrader autograde`` ran on it) can be placed; returns a
    sentence for each one that could not."""
    from nbgrader.api import Gradebook, MissingEntry

    from .exercises import grade_id
    problems = []
    with Gradebook(url) as gb:
        for r in results:
            p = Path(r["notebook"])
            student = _from_nbgrader(p)
            if student is None:
                problems.append(f"{r['notebook']}: not in nbgrader's submitted/STUDENT/ASSIGNMENT/ layout")
                continue
            if not r["tasks"]:
                problems.append(f"{r['notebook']}: no task graded ({r['reason']})")
                continue
            assignment, notebook = p.parent.name, p.stem
            for t in r["tasks"]:
                try:
                    g = gb.find_grade(grade_id(t["task"]), notebook, assignment, student)
                except MissingEntry:
                    problems.append(f"{r['notebook']}: nbgrader's gradebook has no grade {grade_id(t['task'])} of "
                                    f"{student}'s {assignment}/{notebook} (run nbgrader autograde {assignment} first)")
                    continue
                g.manual_score = float(t["points"])
                g.needs_manual_grade = False
            gb.db.commit()
    return problems


def _order(tid: str) -> int:
    ids = [t.id for t in core.tasks_of(tid[:2])]
    return ids.index(tid) if tid in ids else len(ids)


def _num(x) -> str:
    return f"{x:g}"


def _first_line(e) -> str:
    s = str(e).strip().splitlines()
    return s[0][:300] if s else ""


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m kr5lib.grade", description=__doc__.split("\n")[0].replace("``", ""))
    p.add_argument("notebooks", nargs="+", help="the notebooks to grade")
    p.add_argument("--json", action="store_true", help="one JSON object per notebook and line, instead of tables")
    p.add_argument("--csv", metavar="FILE", help="the gradebook: one row per notebook, rewritten (whole, by a "
                   "rename) as soon as each result is known")
    p.add_argument("--record", metavar="FILE", help="append each result to FILE as one JSON line as soon as it "
                   "is known (what --resume reads)")
    p.add_argument("--resume", action="store_true", help="with --record: keep the results FILE holds for "
                   "notebooks whose bytes are unchanged, and grade only the others")
    p.add_argument("--student-from", choices=STUDENT_FROM, default="auto",
                   help="where the student's name comes from: nbgrader's submitted/STUDENT/ASSIGNMENT/ folders, "
                        "the file name (STUDENT_NN_name.ipynb), the folder it is in, or auto (in that order)")
    p.add_argument("--jobs", type=int, default=1, metavar="N", help="grade N notebooks at a time (default 1)")
    p.add_argument("--master", metavar="DIR", help="the master notebooks whose check cells are restored "
                   "(default: the solutions/ folder next to kr5lib)")
    p.add_argument("--save-executed", metavar="DIR",
                   help="also write each executed notebook (outputs and the grader's verdicts) into DIR")
    p.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S, metavar="S",
                   help=f"wall seconds one notebook may take in all (default {DEFAULT_TIMEOUT_S:g})")
    p.add_argument("--task-time", type=float, default=DEFAULT_TASK_TIME_S, metavar="S",
                   help=f"CPU seconds the student's function may use in one task (default {DEFAULT_TASK_TIME_S:g})")
    p.add_argument("--cell-time", type=float, default=DEFAULT_CELL_TIME_S, metavar="S",
                   help=f"CPU seconds one cell may use while the notebook runs (default {DEFAULT_CELL_TIME_S:g})")
    p.add_argument("--memory", type=float, default=sandbox.DEFAULT_MEMORY_BYTES / 2**20, metavar="MB",
                   help="the memory (address space) a kernel may use, in MB "
                        f"(default {sandbox.DEFAULT_MEMORY_BYTES // 2**20})")
    p.add_argument("--gradebook", metavar="URL",
                   help="also put the points into nbgrader's gradebook (e.g. sqlite:///gradebook.db) as the manual "
                        "score of each task's check cell, for notebooks under nbgrader's submitted/STUDENT/ASSIGNMENT/ "
                        "that nbgrader autograde has seen")
    p.add_argument("--unsafe", action="store_true",
                   help="grade without the sandbox where bubblewrap or user namespaces are missing "
                        "(the kernels then run as the grader's own user; every result is marked unsafe)")
    args = p.parse_args(argv)
    opts = Options(args.timeout, args.task_time, args.cell_time, args.unsafe, int(args.memory * 2**20),
                   args.student_from)
    try:
        record = Record(args.record) if args.record else None
        if args.csv:
            check_output_path(args.csv, "the gradebook (--csv)")
    except ValueError as e:
        p.error(str(e))
    if args.resume and record is None:
        p.error("--resume needs --record FILE (the results to resume from)")
    if not args.unsafe and sandbox.missing():
        print(f"python -m kr5lib.grade: cannot grade in the sandbox: {sandbox.missing()}.\n"
              "Install bubblewrap and util-linux (see make install's system step), or give --unsafe to grade "
              "without the sandbox (every result is then marked unsafe).", file=sys.stderr)
        return 2
    before = record.load() if args.resume else {}
    _become_subreaper()
    _lib()
    if args.gradebook:
        from . import exercises  # noqa: F401  (its grade_id, imported before no late import is allowed)
    sys.meta_path.insert(0, _NoLateImports)
    known: list[dict] = []
    kept_ids = {id(r) for r in before.values()}

    def progress(i, n, r):
        print(f"[{i}/{n}] {r['notebook']}: {r['score']:g}/{r['max']}" + (f" ({r['reason']})" if r["reason"] else "")
              + (" (kept from the record)" if id(r) in kept_ids else ""), file=sys.stderr, flush=True)
        known.append(r)
        if args.csv:
            write_csv(known, args.csv)
        if record is not None and id(r) not in kept_ids:
            record.append(r)                # last: a result recorded is in the gradebook too
        print(json.dumps(r, ensure_ascii=False) if args.json else format_report(r) + "\n", flush=True)

    print(f"grading {len(args.notebooks)} notebook(s) with {max(args.jobs, 1)} job(s)"
          + (" WITHOUT the sandbox (--unsafe)" if args.unsafe else " in the sandbox") + " ...",
          file=sys.stderr, flush=True)
    results = grade_paths(args.notebooks, args.master, opts, max(args.jobs, 1), args.save_executed, progress, before)
    if args.csv:
        write_csv(results, args.csv)            # in the order the notebooks were given
    placed = True
    if args.gradebook:
        problems = to_gradebook(results, args.gradebook)
        for line in problems:
            print(f"gradebook: {line}", file=sys.stderr)
        placed = not problems
    return 1 if any(r["reason"] for r in results) or not placed else 0


if __name__ == "__main__":
    sys.exit(main())
