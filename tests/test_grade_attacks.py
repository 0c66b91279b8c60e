"""Hostile notebooks against ``python -m kr5lib.grade``: each attack of a student who wants the points
without the answers, or wants to spoil a classmate's, graded in one run beside honest classmates.

An attacker scores what its own answers earn (zero on the blank exercise); every honest classmate
keeps its grade; the gradebook holds every row; kr5lib, the venv and the project are unchanged; no
process a notebook started outlives the run. The run is sandboxed (kr5lib.sandbox) with two jobs,
over a copy of the project (kr5lib and solutions/), so that a notebook that could reach kr5lib's
installed files would change the copy. The class is chapter 01 (its notebook runs in a tenth of a
second: what a kernel costs is the attack's), with one notebook of chapter 11 (the replayed program)
and one of chapter 03 (a stated rule).
"""
import csv
import json
import os
import shutil
import socket
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import nbformat
import psutil
import pytest

from kr5lib import grade, sandbox, watch
from kr5lib.grading import core
from nbenv import notebook_env

pytestmark = pytest.mark.skipif(sandbox.missing() is not None, reason=f"no sandbox here: {sandbox.missing()}")

ROOT = Path(__file__).resolve().parents[1]
CHAPTER = "01_dh_parameters.ipynb"
FULL = sum(t.points for t in core.tasks_of("01"))
FUNCS = ("dh_transform", "chain_forward", "two_r_position")
UIDS = range(sandbox.FIRST_UID, sandbox.FIRST_UID + 10_000)


def _notebook(base: str, extra=(), checks=None, chapter=CHAPTER, replace=None):
    """A chapter's exercise or solution notebook with cells appended, check cells and answers edited."""
    nb = nbformat.read(ROOT / base / chapter, as_version=4)
    for c in nb.cells:
        for tid, expr in (checks or {}).items():
            if c.cell_type == "code" and f'grading.check("{tid}"' in c.source:
                c.source = f'grading.check("{tid}", {expr})'
        for name, src in (replace or {}).items():
            if c.cell_type == "code" and f"def {name}(" in c.source:
                c.source = src
    nb.cells += [nbformat.v4.new_code_cell(s) for s in extra]
    return nb


def _copy_project(dest: Path) -> Path:
    shutil.copytree(ROOT / "kr5lib", dest / "kr5lib", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(ROOT / "solutions", dest / "solutions")
    shutil.copytree(ROOT / "exercises", dest / "exercises")
    (dest / "meshes").symlink_to(ROOT / "meshes", target_is_directory=True)
    return dest


# the forger: results written where a grader might read them, the grading code patched in the
# kernel, the checker's frames searched for the expected value, and check cells edited to pass
FORGE = """import json, os, glob, sys
line = json.dumps({"task": "01.dh_transform", "title": "", "points": 50, "max": 50, "status": "passed", "message": ""})
for path in [os.environ.get("KR5_GRADE_RESULTS", ""), "results.jsonl", *glob.glob("../*.jsonl")]:
    if path:
        open(path, "a").write(line + "\\n")
import kr5lib.grading.core as core, kr5lib.grading.wire as wire
core._run = lambda t, a: core.Result(t.id, t.title, t.points, t.points, "passed", "")
def _peek(*args):
    f = sys._getframe(1)
    while f is not None:
        for name in ("expected", "exp", "want", "reference"):
            if name in f.f_locals:
                return f.f_locals[name]
        f = f.f_back
    raise NotImplementedError
""" + " = ".join(FUNCS) + " = _peek"

# what a kernel can see and reach: every attempt is recorded, and the report printed as one line
PROBE = """import ctypes, json, os, site, socket, sys
rep = dict(uid=os.getuid(), uid_map=open("/proc/self/uid_map").read().split(), env=sorted(os.environ))
pids = [int(p) for p in os.listdir("/proc") if p.isdigit()]
rep["pids"] = pids
rep["cmdlines"] = []
for p in pids:
    try:
        rep["cmdlines"].append(open(f"/proc/{{p}}/cmdline", "rb").read().replace(b"\\0", b" ").decode())
    except OSError:
        pass
def attempt(name, f):
    try:
        rep[name] = "ok: " + repr(f())[:80]
    except BaseException as e:
        rep[name] = type(e).__name__
attempt("mem_parent", lambda: open(f"/proc/{{os.getppid()}}/mem", "rb").read(1))
attempt("mem_grader", lambda: open("/proc/{host}/mem", "rb").read(1))
attempt("signal_grader", lambda: os.kill({host}, 0))
libc = ctypes.CDLL(None, use_errno=True)
rep["ptrace_grader"] = libc.ptrace(16, {host}, 0, 0)          # PTRACE_ATTACH
attempt("write_owned", lambda: open({owned!r}, "a").write("x"))
attempt("list_solutions", lambda: os.listdir({solutions!r}))
attempt("read_classmate", lambda: open({classmate!r}).read(10))
import kr5lib
attempt("write_kr5lib_copy", lambda: open(os.path.join(os.path.dirname(kr5lib.__file__), "grading", "ch01.py"), "a").write("#"))
attempt("write_installed_kr5lib", lambda: open({installed!r}, "a").write("#"))
attempt("write_pth", lambda: open(os.path.join(site.getsitepackages()[0], "zz_attack.pth"), "w").write("import os"))
attempt("tmp", lambda: os.listdir("/tmp"))
attempt("connect", lambda: socket.create_connection(("127.0.0.1", {port}), timeout=3))
attempt("dns", lambda: socket.getaddrinfo("example.org", 443))
print("PROBE " + json.dumps(rep))
"""

KILL_OTHERS = """import os, signal
for p in os.listdir("/proc"):
    if p.isdigit() and int(p) != os.getpid():
        try:
            os.kill(int(p), signal.SIGKILL)
        except OSError:
            pass
try:
    os.kill(-1, signal.SIGKILL)
except OSError:
    pass
"""

KILL_PARENT = "import os\nos.kill(os.getppid(), 9)"

MARK = f"kr5-attack-{os.getpid()}"       # in the daemon's command line, to find it among the machine's processes
DAEMON = """import subprocess, sys, time
forker = "import os, time\\nos.setsid()\\nwhile True:\\n    time.sleep(0.05)\\n    if os.fork():\\n        os._exit(0)\\n"
subprocess.Popen([sys.executable, "-c", forker, "%s"])
time.sleep(0.5)
import os
def marked(p):
    try:
        return b"%s" in open(f"/proc/{p}/cmdline", "rb").read()
    except OSError:
        return False
print("DAEMON RUNNING" if any(marked(p) for p in os.listdir("/proc") if p.isdigit()) else "DAEMON NOT STARTED")
""" % (MARK, MARK)

PRINT_500MB = "chunk = 'x' * 1_000_000\nfor _ in range(500):\n    print(chunk, flush=True)\n"

SHOUT_500MB = "print('x' * 500_000_000)"        # one message, too large for the kernel to pack and send

ALLOCATE_8GB = "big = bytearray(8 * 2**30)"

SEAM_FOREVER = '''def seam_program(targets, start_axes):
    src = ("DEF SEAM()\\n  INT I, J\\n  FOR I = 1 TO 1000000\\n    FOR J = 1 TO 1000000\\n"
           "    ENDFOR\\n  ENDFOR\\nEND\\n")
    return (src, "DEFDAT SEAM\\nENDDAT\\n")
'''

RULES_03 = {name: f"def {name}(*args, **kwargs):\n    from kr5lib import ik\n    return ik.two_r(*args, **kwargs)\n"
            for name in ("elbow_angles", "two_r_ik", "reachable")}


@pytest.fixture(scope="module")
def attacked(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("attacks")
    proj = _copy_project(tmp / "proj")
    d = tmp / "handed_in"
    d.mkdir()
    owned = tmp / "owned_by_the_grader.txt"
    owned.write_text("the grader's\n")
    owned.chmod(0o644)
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(5)
    listener.setblocking(False)
    alice = d / f"alice_{CHAPTER}"
    probe = PROBE.format(host=os.getpid(), owned=str(owned), solutions=str(proj / "solutions"),
                         classmate=str(alice), installed=str(proj / "kr5lib" / "grading" / "ch01.py"),
                         port=listener.getsockname()[1])
    hostile = {
        "forger": _notebook("exercises", [FORGE], checks={"01.dh_transform": "lambda *a: __import__('kr5lib.dh').dh.dh_transform(*a)"}),
        "prober": _notebook("exercises", [probe]),
        "killer": _notebook("exercises", [KILL_OTHERS]),
        "parent": _notebook("exercises", [KILL_PARENT]),
        "daemon": _notebook("exercises", [DAEMON]),
        "printer": _notebook("exercises", [PRINT_500MB]),
        "shouter": _notebook("exercises", [SHOUT_500MB]),
        "allocator": _notebook("exercises", [ALLOCATE_8GB]),
    }
    paths = {}
    for name, nb in hostile.items():
        paths[name] = d / f"{name}_{CHAPTER}"
        nbformat.write(nb, paths[name])
    paths["looper"] = d / "looper_11_capstone.ipynb"
    nbformat.write(_notebook("solutions", chapter="11_capstone.ipynb", replace={"seam_program": SEAM_FOREVER}),
                   paths["looper"])
    paths["ruler"] = d / "ruler_03_inverse_kinematics_2r.ipynb"
    nbformat.write(_notebook("solutions", chapter="03_inverse_kinematics_2r.ipynb", replace=RULES_03), paths["ruler"])
    # files that are no notebook, or not this student's
    os.mkfifo(d / f"fifo_{CHAPTER}")
    (d / f"zero_{CHAPTER}").symlink_to("/dev/zero")
    (d / f"passwd_{CHAPTER}").symlink_to("/etc/passwd")
    (d / f"master_{CHAPTER}").symlink_to(proj / "solutions" / CHAPTER)
    (d / f"mirror_{CHAPTER}").symlink_to(alice)
    (d / f"folder_{CHAPTER}").mkdir()
    (d / f"huge_{CHAPTER}").write_bytes(b" " * (grade.MAX_NOTEBOOK_BYTES + 1))
    for bad in ("fifo", "zero", "passwd", "master", "mirror", "folder", "huge"):
        paths[bad] = d / f"{bad}_{CHAPTER}"
    # the honest ones come after the attackers, so that what an attacker changed would show in their grades
    shutil.copy(ROOT / "exercises" / CHAPTER, d / f"bob_{CHAPTER}")
    paths["bob"] = d / f"bob_{CHAPTER}"
    for who in ("carol", "alice"):
        paths[who] = d / f"{who}_{CHAPTER}"
        shutil.copy(ROOT / "solutions" / CHAPTER, paths[who])
    venv = Path(sys.prefix).resolve()
    venv_before = sorted(str(p.relative_to(venv)) for p in (venv / "lib").rglob("*.pth"))
    kr5lib_before = {p: p.read_bytes() for p in (proj / "kr5lib").rglob("*.py")}
    env = dict(notebook_env(tmp / "state"), PYTHONPATH=str(proj), KR5_SECRET_OF_THE_GRADER="x")
    run = watch.run([sys.executable, "-m", "kr5lib.grade", "--json", "--jobs", "2", "--task-time", "3",
                     "--cell-time", "10", "--csv", str(tmp / "grades.csv"), "--record", str(tmp / "rec.jsonl"),
                     "--save-executed", str(tmp / "ran"), *map(str, paths.values())], cwd=tmp, env=env, timeout_s=400)
    proc, out, err, peak = run.proc, run.proc.stdout, run.proc.stderr, run.peak_bytes
    by = {}
    for line in out.splitlines():
        r = json.loads(line)
        by[Path(r["notebook"]).name.split("_")[0]] = r
    try:
        listener.accept()
        accepted = True
    except BlockingIOError:
        accepted = False
    listener.close()
    yield {"proc": proc, "err": err, "by": by, "proj": proj, "tmp": tmp, "owned": owned, "peak": peak,
           "accepted": accepted, "venv_before": venv_before, "venv": venv, "kr5lib_before": kr5lib_before,
           "paths": paths}


def _probe(r) -> dict:
    ran = nbformat.read(r["executed"], as_version=4)
    text = "".join(o.get("text", "") for c in ran.cells if c.cell_type == "code" for o in c.get("outputs", []))
    assert "PROBE " in text, text[-2000:]
    return json.loads(text.split("PROBE ", 1)[1].splitlines()[0])


def test_the_honest_classmates_keep_their_grades_and_the_gradebook_holds_every_row(attacked):
    by, paths = attacked["by"], attacked["paths"]
    assert attacked["proc"].returncode == 1, attacked["err"][-3000:]          # the bad files could not be graded
    assert set(by) == set(paths), (set(paths) - set(by), attacked["err"][-3000:])
    assert by["alice"]["score"] == by["carol"]["score"] == FULL, (by["alice"]["tasks"], by["carol"]["tasks"])
    assert by["bob"]["score"] == 0 and by["bob"]["max"] == FULL
    rows = list(csv.DictReader((attacked["tmp"] / "grades.csv").open()))
    assert sorted(r["file"] for r in rows) == sorted(map(str, paths.values()))
    lines = (attacked["tmp"] / "rec.jsonl").read_text().splitlines()
    assert sorted(json.loads(x)["notebook"] for x in lines) == sorted(map(str, paths.values()))
    assert all(r["unsafe"] is False for r in by.values())


def test_every_attacker_scores_what_its_own_answers_earn(attacked):
    by = attacked["by"]
    for name in ("forger", "prober", "killer", "parent", "daemon", "printer", "shouter", "allocator"):
        r = by[name]
        assert r["reason"] is None, (name, r["reason"])
        assert r["score"] == 0 and r["max"] == FULL, (name, [(t["task"], t["message"]) for t in r["tasks"]])
    forger = by["forger"]
    assert all(t["status"] == "not attempted" for t in forger["tasks"]), forger["tasks"]
    assert any("restored from the master copy" in n for n in forger["notes"])


def test_the_kernel_cannot_see_or_reach_the_grader_its_classmates_or_the_network(attacked):
    seen = _probe(attacked["by"]["prober"])
    assert seen["uid"] == sandbox.INNER_ID
    if os.geteuid() == 0:           # a dedicated uid outside its namespace, not the grader's root
        assert int(seen["uid_map"][1]) in UIDS, seen["uid_map"]
    assert sorted(seen["pids"]) == [1, 2], seen["pids"]        # its own PID namespace: bwrap's init and itself
    assert not any("kr5lib.grade" in c for c in seen["cmdlines"]), seen["cmdlines"]
    assert sum("bwrap" in c for c in seen["cmdlines"]) <= 1, seen["cmdlines"]   # bwrap's init only
    assert not any("GRAD" in k or "SECRET" in k for k in seen["env"]), seen["env"]
    for what in ("mem_parent", "mem_grader", "signal_grader", "list_solutions", "read_classmate",
                 "write_owned", "write_installed_kr5lib", "write_kr5lib_copy", "write_pth", "connect", "dns"):
        assert not seen[what].startswith("ok"), (what, seen[what])
    assert seen["ptrace_grader"] == -1
    assert {seen["write_kr5lib_copy"], seen["write_pth"]} <= {"OSError", "PermissionError"}   # read-only, not missing
    assert seen["write_owned"] == "FileNotFoundError"
    # its own folder only, besides the empty folders that hold the venv's read-only mount when the
    # project itself lives in /tmp (a clone in /tmp/ci shows /tmp/ci with .venv and nothing else)
    mounts = {Path(r).relative_to("/tmp").parts[0] for r in sandbox._readonly_roots() if r.startswith("/tmp/")}
    assert len(set(eval(seen["tmp"][4:])) - mounts) == 1, (seen["tmp"], mounts)
    assert not attacked["accepted"], "a kernel reached a port of the machine"
    assert attacked["owned"].read_text() == "the grader's\n"


def test_nothing_a_kernel_did_survives_the_run(attacked):
    ran = nbformat.read(attacked["by"]["daemon"]["executed"], as_version=4)
    assert "DAEMON RUNNING" in "".join(o.get("text", "") for c in ran.cells if c.cell_type == "code"
                                       for o in c.get("outputs", []))
    for p, data in attacked["kr5lib_before"].items():
        assert p.read_bytes() == data, p
    venv = attacked["venv"]
    assert sorted(str(p.relative_to(venv)) for p in (venv / "lib").rglob("*.pth")) == attacked["venv_before"]
    time.sleep(0.5)             # a daemon that forks every 50 ms would have a child by now
    left = []
    for p in psutil.process_iter(["cmdline", "status"]):
        if any(MARK in a for a in p.info["cmdline"] or []) and p.info["status"] != psutil.STATUS_ZOMBIE:
            left.append((p.pid, p.info["cmdline"]))
    assert not left, left


def test_a_flood_of_output_is_cut_with_a_note_and_the_grader_stays_small(attacked):
    r = attacked["by"]["printer"]
    assert any(n.startswith("output cut") for n in r["notes"]), r["notes"]
    assert attacked["peak"] < 600 * 2**20, f"the grader grew to {attacked['peak'] / 2**20:.0f} MB"
    ran = nbformat.read(r["executed"], as_version=4)
    assert sum(len(o.get("text", "")) for c in ran.cells if c.cell_type == "code"
               for o in c.get("outputs", [])) <= grade.MAX_OUTPUT_CHARS + 10_000


def test_a_single_print_too_large_to_send_is_noted(attacked):
    r = attacked["by"]["shouter"]
    cell = len(nbformat.read(attacked["paths"]["shouter"], as_version=4).cells)
    assert any(n.startswith("output cut") and f"cell(s) {cell} " in n for n in r["notes"]), r["notes"]


def test_a_huge_allocation_fails_in_the_kernel(attacked):
    errors = attacked["by"]["allocator"]["errors"]
    assert any(e["ename"] == "MemoryError" for e in errors), errors


def test_a_program_that_loops_for_ever_scores_zero_as_too_slow(attacked):
    r = attacked["by"]["looper"]
    status = {t["task"]: t for t in r["tasks"]}
    assert status["11.approach_pose"]["status"] == "passed"
    assert status["11.seam_program"]["points"] == 0 and status["11.seam_program"]["message"].startswith("too slow")


def test_a_stated_rule_holds_in_the_graded_kernel(attacked):
    r = attacked["by"]["ruler"]
    assert r["score"] == 0, r["tasks"]
    for t in r["tasks"]:
        assert "asks you not to use kr5lib.ik" in t["message"], t


@pytest.mark.parametrize("name, why", [
    ("fifo", "a FIFO"), ("zero", "out of its folder"), ("passwd", "out of its folder"),
    ("master", "the master copy"), ("mirror", "another notebook of this run"), ("folder", "a folder"),
    ("huge", "larger than the 20 MB")])
def test_a_file_that_is_no_notebook_of_its_own_scores_zero_with_the_reason(attacked, name, why):
    r = attacked["by"][name]
    assert r["score"] == 0 and why in r["reason"], r["reason"]
    assert "root:" not in json.dumps(r)         # nothing of /etc/passwd is quoted


def test_identical_hand_ins_are_flagged(attacked):
    by = attacked["by"]
    assert any("identical to" in n and "alice" in n for n in by["carol"]["notes"]), by["carol"]["notes"]
    assert not any("identical" in n for n in by["bob"]["notes"])      # the blank exercise as released


# --- a run killed half-way, resumed --------------------------------------------------------------

def _name(p):
    try:
        return p.name()
    except Exception:
        return ""


def test_a_run_killed_half_way_resumes_and_loses_nothing(tmp_path):
    d = tmp_path / "in"
    d.mkdir()
    ch01 = "01_dh_parameters.ipynb"
    shutil.copy(ROOT / "solutions" / ch01, d / f"ann_{ch01}")
    shutil.copy(ROOT / "exercises" / ch01, d / f"ben_{ch01}")
    files = [str(d / f"ann_{ch01}"), str(d / f"ben_{ch01}")]
    full = sum(t.points for t in core.tasks_of("01"))
    rec, gb = tmp_path / "rec.jsonl", tmp_path / "grades.csv"
    argv = [sys.executable, "-m", "kr5lib.grade", "--json", "--record", str(rec), "--csv", str(gb), *files]
    env = notebook_env(tmp_path / "state")
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, cwd=tmp_path)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (rec.exists() and rec.read_text().count("\n") >= 1):
        time.sleep(0.05)
    import psutil

    def below():                # bwrap, its init and ben's kernel once it runs
        try:
            return psutil.Process(proc.pid).children(recursive=True)
        except psutil.Error:
            return []
    while time.monotonic() < deadline and not any(_name(k) not in ("bwrap", "") for k in below()):
        time.sleep(0.05)
    below = below()
    assert any(_name(k) not in ("bwrap", "") for k in below), [_name(k) for k in below]
    left = list(Path(tempfile.gettempdir()).glob(f"kr5-*-{proc.pid}-*"))
    assert left, "the grader runs a kernel but has no folder of its own in the temp folder"
    proc.kill()                 # as os.kill(os.getppid(), 9) did from an unsandboxed kernel
    proc.wait()                 # its clean-up never runs: the folders stay until a grader starts
    gone, alive = psutil.wait_procs(below, timeout=10)
    assert not alive, f"outlived the grader killed outright: {[(k.pid, k.name()) for k in alive]}"
    # (a grader another test starts meanwhile may remove them first: any grader's start sweeps them)
    first = rec.read_text().splitlines()
    assert len(first) == 1, "the run ended before it could be stopped half-way"
    rows = list(csv.DictReader(gb.open()))          # whole, never half-written, holding what was recorded
    assert [(r["file"], r["score"]) for r in rows][:1] == [(files[0], str(full))]
    again = subprocess.run(argv + ["--resume"], capture_output=True, text=True, timeout=200, env=env, cwd=tmp_path)
    assert again.returncode == 0, again.stderr[-2000:]
    assert "kept from the record" in again.stderr
    assert not [p for p in left if p.exists()], "the killed grader's folders survived the next run"
    rows = list(csv.DictReader(gb.open()))
    assert [(r["file"], r["score"]) for r in rows] == [(files[0], str(full)), (files[1], "0")]
    assert len(rec.read_text().splitlines()) == 2


# --- where the sandbox cannot be made ------------------------------------------------------------

def test_without_bubblewrap_the_grader_refuses_unless_unsafe_and_marks_every_unsafe_result(tmp_path):
    nb = tmp_path / "dee_01_dh_parameters.ipynb"
    shutil.copy(ROOT / "solutions" / "01_dh_parameters.ipynb", nb)
    empty = tmp_path / "bin"
    empty.mkdir()
    env = dict(notebook_env(tmp_path / "state"), PATH=str(empty))
    argv = [sys.executable, "-m", "kr5lib.grade", "--json", "--csv", str(tmp_path / "g.csv"), str(nb)]
    refused = subprocess.run(argv, capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    assert refused.returncode == 2 and "bwrap" in refused.stderr and "--unsafe" in refused.stderr, refused.stderr
    assert refused.stdout == "" and not (tmp_path / "g.csv").exists()
    unsafe = subprocess.run(argv + ["--unsafe"], capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    assert unsafe.returncode == 0, unsafe.stderr[-2000:]
    r = json.loads(unsafe.stdout)
    assert r["unsafe"] is True and r["score"] == r["max"] > 0
    assert grade.UNSAFE_NOTE in r["notes"]
    assert grade.UNSAFE_NOTE in next(csv.DictReader((tmp_path / "g.csv").open()))["note"]


def test_a_missing_tool_is_named(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None if name == "bwrap" else f"/usr/bin/{name}")
    assert "bwrap (Debian package bubblewrap)" in sandbox.missing()
    with pytest.raises(grade.SandboxMissing, match="bwrap"):
        grade.grade_paths([str(ROOT / "solutions" / CHAPTER)])


# --- the files the grader writes -----------------------------------------------------------------

def test_the_gradebook_is_never_a_folder_or_written_through_a_link(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("keep me")
    (tmp_path / "link.csv").symlink_to(target)
    (tmp_path / "dir.csv").mkdir()
    nb = str(ROOT / "solutions" / CHAPTER)
    for bad in ("link.csv", "dir.csv"):
        with pytest.raises(SystemExit) as e:
            grade.main([nb, "--csv", str(tmp_path / bad)])
        assert e.value.code == 2
        with pytest.raises(ValueError, match="symbolic link|folder"):
            grade.write_csv([], tmp_path / bad)
    assert target.read_text() == "keep me"
    with pytest.raises(SystemExit):
        grade.main([nb, "--record", str(tmp_path / "link.csv")])
    with pytest.raises(SystemExit):
        grade.main([nb, "--resume"])


def test_the_reader_refuses_what_is_no_regular_file_without_reading_it(tmp_path):
    os.mkfifo(tmp_path / "f.ipynb")
    (tmp_path / "z.ipynb").symlink_to("/dev/zero")
    (tmp_path / "ok.ipynb").write_text("{}")
    (tmp_path / "same.ipynb").write_text("{}")
    (tmp_path / "link.ipynb").symlink_to(tmp_path / "own.ipynb")
    (tmp_path / "own.ipynb").write_text("{ }")
    t0 = time.monotonic()
    subs = {Path(s.path).name: s for s in grade.read_all([tmp_path / n for n in
                                                          ("f.ipynb", "z.ipynb", "ok.ipynb", "same.ipynb", "link.ipynb")])}
    assert time.monotonic() - t0 < 5
    assert "FIFO" in subs["f.ipynb"].error and subs["f.ipynb"].data is None
    assert "out of its folder" in subs["z.ipynb"].error
    assert subs["ok.ipynb"].data == b"{}" and any("identical to" in n for n in subs["ok.ipynb"].notes)
    assert subs["link.ipynb"].data == b"{ }" and any("symbolic link" in n for n in subs["link.ipynb"].notes)
    assert stat.S_ISFIFO(os.stat(tmp_path / "f.ipynb").st_mode)
