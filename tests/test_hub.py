"""The class end to end on a real JupyterHub: release, fetch, submit, collect, grade, feedback, the CSV.

The test starts the hub of hub/jupyterhub_config.py on 127.0.0.1 (free ports) with three local student
accounts and an instructor, made with useradd and removed afterwards (it needs root, as the course's
machines and CI run; elsewhere it is skipped and says why). One student's server is spawned through
the hub's REST API with a token, and that student fetches, answers and submits through it (nbgrader's
assignment list on her server, behind the hub's proxy); the two others use nbgrader's command line as
themselves. The instructor releases chapter 01, collects, autogrades with nbgrader, grades with
kr5lib.grade (extra options from KR5_GRADE_ARGS, tests/nbenv.py), generates and returns feedback,
and the student fetches it. Each score is held to what it earned: the full one full marks, the blank
zero, the hostile one (it replaces grading.check under nbgrader) zero in kr5lib.grade's CSV, although
nbgrader's autograde gives it full marks. Afterwards the hub, the proxy and every server are stopped,
and no process, account or folder of the test is left.

Marked ``hub``: ``make test PYTEST_ARGS='-n 2 -m "not hub"'`` leaves it out. It took 445-474 s on a 2-core machine at
a load average of 10-20 (docs/class.md); most of it is nbgrader's and Python's start-up, ten times over.
"""
import csv
import json
import os
import pwd
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import sysconfig
import tempfile
import time
import urllib.error
import urllib.parse
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import nbformat
import pytest

from kr5lib.grading import core
from nbenv import GRADE_COMMAND
from test_nbgrader import FORGERY, course_config

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
SITE = Path(sysconfig.get_paths()["purelib"])
CHAPTER = "01_dh_parameters"
PROXY = ROOT / "hub" / "node_modules" / ".bin" / "configurable-http-proxy"

needs_root = pytest.mark.skipif(os.geteuid() != 0 or not shutil.which("useradd"),
                                reason="the hub test makes local accounts: it runs as root (as on the course's "
                                       "machines and CI)")


def course_files() -> list[str]:
    """The Makefile's COURSE_FILES: what students get of the repository."""
    line = next(l for l in (ROOT / "Makefile").read_text().splitlines() if l.startswith("COURSE_FILES"))
    return line.split(":=", 1)[1].split()


def test_the_image_and_binder_get_the_student_copy_only():
    files = course_files()
    assert "solutions" not in files and "tests" not in files and "exercises" in files
    allowed = [l[1:] for l in (ROOT / ".dockerignore").read_text().splitlines() if l.startswith("!")]
    assert allowed == files, ".dockerignore lets another list of files into the image than make hub-course copies"
    assert "*" in (ROOT / ".dockerignore").read_text().splitlines()           # everything else is left out
    assert "test ! -e solutions" in (ROOT / "Dockerfile").read_text()
    assert "print-course-files" in (ROOT / "binder" / "postBuild").read_text()
    assert (ROOT / "binder" / "requirements.txt").read_text().splitlines()[-1] == "-r ../environment.txt"


def test_the_student_copy_of_the_course_holds_no_solutions(tmp_path):
    dest = tmp_path / "course"
    env = {k: v for k, v in os.environ.items() if k != "MAKEFLAGS"}
    subprocess.run(["make", "--no-print-directory", "-s", "hub-course", f"COURSE_DEST={dest}"], cwd=ROOT, env=env,
                   check=True, capture_output=True, timeout=120)
    assert sorted(p.name for p in dest.iterdir()) == sorted(course_files())
    assert not list(dest.rglob("*solution*.ipynb")) and not (dest / "solutions").exists()
    assert sorted(p.name for p in (dest / "exercises").glob("*.ipynb")) == \
        sorted(p.name for p in (ROOT / "solutions").glob("*.ipynb"))


def _free_ports(n: int) -> int:
    """The first of n consecutive free ports on 127.0.0.1."""
    for _ in range(50):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            first = s.getsockname()[1]
        if first + n > 65535:
            continue
        socks = []
        try:
            for p in range(first, first + n):
                s = socket.socket()
                socks.append(s)
                s.bind(("127.0.0.1", p))
            return first
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError("no run of free ports on 127.0.0.1")


def _runnable_by_all(path: Path) -> bool:
    """Whether an account other than root can execute ``path`` (every folder above it searchable)."""
    real = Path(os.path.realpath(path))
    return bool(real.stat().st_mode & 0o001) and all(p.stat().st_mode & 0o001 for p in real.parents)


def _run(cmd, user=None, env=None, cwd=None, timeout=300, check=True):
    """Run cmd (as ``user`` through runuser); the CompletedProcess, or a failure quoting its output."""
    if user:
        cmd = ["runuser", "-u", user, "--", "env", *[f"{k}={v}" for k, v in (env or {}).items()], *cmd]
        env = None
    proc = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        pytest.fail(f"{' '.join(map(str, cmd))[-400:]} exited {proc.returncode}:\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}")
    return proc


class Hub:
    """The class's machine: accounts, course copy, exchange and a running JupyterHub."""

    def __init__(self):
        self.tag = secrets.token_hex(3)
        self.tmp = Path(tempfile.mkdtemp(prefix="kr5-hub-"))
        self.tmp.chmod(0o755)                       # the accounts' homes are in here
        self.students = {role: f"kr5{self.tag}{role[0]}" for role in ("full", "blank", "hostile")}
        self.instructor = f"kr5{self.tag}i"
        self.groups = {"students": f"kr5{self.tag}s", "instructors": f"kr5{self.tag}t"}
        self.token = secrets.token_hex(24)
        self.users, self.made_groups, self.proc, self.log = [], [], None, None
        self.port = _free_ports(3)
        self.url = f"http://127.0.0.1:{self.port}"

    # -- setting up ----------------------------------------------------------------------------------
    def make_accounts(self):
        for g in self.groups.values():
            _run(["groupadd", g])
            self.made_groups.append(g)
        (self.tmp / "home").mkdir(mode=0o755)
        for name, group in [*((s, self.groups["students"]) for s in self.students.values()),
                            (self.instructor, self.groups["instructors"])]:
            _run(["useradd", "--create-home", "--home-dir", str(self.tmp / "home" / name), "--gid", group,
                  "--shell", "/bin/sh", name])
            self.users.append(name)

    def home(self, user) -> Path:
        return self.tmp / "home" / user

    def user_env(self, user, **extra) -> dict:
        """What a user's own shell would have: HOME, USER, PATH to the venv, the course's nbgrader config."""
        home = self.home(user)
        env = {"HOME": str(home), "USER": user, "LOGNAME": user, "PATH": f"{self.python.parent}:/usr/bin:/bin",
               "JUPYTER_CONFIG_PATH": str(self.tmp / "nbgrader"), "JUPYTER_DATA_DIR": str(home / ".local/share/jupyter"),
               "JUPYTER_RUNTIME_DIR": str(home / ".local/share/jupyter/runtime"), "IPYTHONDIR": str(home / ".ipython"),
               "MPLCONFIGDIR": str(home / ".matplotlib"), "MPLBACKEND": "Agg", "KR5_FAST": "1",
               "PYDEVD_DISABLE_FILE_VALIDATION": "1"}
        env.update(extra)
        return env

    def make_python(self):
        """The interpreter the accounts run: the venv's, else (its Python lies in a folder only root may
        enter, as pyenv's under /root) a venv of the system's Python of the same version over the
        venv's packages, as docs/class.md tells an instructor to set up."""
        if _runnable_by_all(Path(sys.executable)):
            self.python = BIN / "python"
            return
        system = Path(f"/usr/bin/python{sys.version_info.major}.{sys.version_info.minor}")
        if not system.exists() or not _runnable_by_all(system):
            pytest.skip(f"no Python {sys.version_info.major}.{sys.version_info.minor} that other accounts may run")
        venv = self.tmp / "venv"
        _run([str(system), "-m", "venv", "--without-pip", str(venv)])
        own = Path(_run([str(venv / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]
                        ).stdout.strip())
        (own / "kr5-course.pth").write_text(f"import site; site.addsitedir({str(SITE)!r})\n")
        # Jupyter's data and config of the venv (the lab's assets, nbconvert's templates, the extensions)
        for sub in ("share", "etc"):
            (venv / sub).mkdir(exist_ok=True)
            (venv / sub / "jupyter").symlink_to(BIN.parent / sub / "jupyter")
        # nbgrader calls alembic by name
        (venv / "bin" / "alembic").write_text(f"#!{venv / 'bin' / 'python'}\nfrom alembic.config import main\nmain()\n")
        (venv / "bin" / "alembic").chmod(0o755)
        self.python = venv / "bin" / "python"

    def make_course(self):
        # the student copy of the course, made by the project's own target
        _run(["make", "--no-print-directory", "-s", "hub-course", f"COURSE_DEST={self.tmp / 'course'}"], cwd=ROOT,
             env={k: v for k, v in os.environ.items() if k != "MAKEFLAGS"})
        exchange = self.tmp / "exchange"
        exchange.mkdir()
        exchange.chmod(0o1777)
        (self.tmp / "nbgrader").mkdir()
        (self.tmp / "nbgrader" / "nbgrader_config.py").write_text(
            "c = get_config()\n"
            f"c.Exchange.root = {str(exchange)!r}\n"
            "c.CourseDirectory.course_id = 'kr5'\n")
        # the instructor's course folder: chapter 01's solution as the source of assignment ps
        course = self.home(self.instructor) / "kr5"
        (course / "source" / "ps").mkdir(parents=True)
        shutil.copy(ROOT / "solutions" / f"{CHAPTER}.ipynb", course / "source" / "ps")
        (course / "nbgrader_config.py").write_text(course_config(course) + f"c.Exchange.root = {str(exchange)!r}\n")
        _run(["chown", "-R", f"{self.instructor}:{self.groups['instructors']}", str(course)])
        self.course = course

    def instructor_run(self, *args, timeout=300):
        """nbgrader as the instructor, with the instructor's kr5lib (the checkout with solutions/). It runs
        as root with the project's venv: on these machines that venv's Python lies under /root, and the
        system Python's venv of make_python, enough for the students, fails nbgrader's HTML feedback."""
        env = dict(self.user_env(self.instructor, PYTHONPATH=str(ROOT)), PATH=f"{BIN}:/usr/bin:/bin")
        return _run([str(BIN / "python"), "-m", "nbgrader", *args], env=env, cwd=self.course, timeout=timeout)

    def student_run(self, user, *args):
        env = self.user_env(user, PYTHONPATH=str(self.tmp / "course"))
        return _run([str(self.python), "-m", "nbgrader", *args], user=user, env=env, cwd=self.home(user))

    # -- the hub ---------------------------------------------------------------------------------------
    def start(self):
        env = dict(os.environ, KR5_HUB_IP="127.0.0.1", KR5_HUB_PORT=str(self.port), KR5_HUB_INTERNAL=str(self.port + 1),
                   KR5_HUB_STATE=str(self.tmp / "state"), KR5_HUB_COURSE=str(self.tmp / "course"),
                   KR5_HUB_NBGRADER=str(self.tmp / "nbgrader"), KR5_HUB_STUDENTS=self.groups["students"],
                   KR5_HUB_INSTRUCTORS=self.groups["instructors"], KR5_HUB_API_TOKEN=self.token,
                   KR5_HUB_PYTHON=str(self.python))
        env.pop("PYTHONPATH", None)
        (self.tmp / "state").mkdir(mode=0o700)
        self.log = open(self.tmp / "state" / "hub.log", "w")
        self.proc = subprocess.Popen([str(BIN / "jupyterhub"), "-f", str(ROOT / "hub" / "jupyterhub_config.py")],
                                     cwd=self.tmp / "state", env=env, stdout=self.log, stderr=subprocess.STDOUT,
                                     start_new_session=True)
        deadline = time.time() + 60
        while time.time() < deadline:
            if self.proc.poll() is not None:
                pytest.fail(f"the hub exited {self.proc.returncode}:\n{self.hub_log()}")
            try:
                if self.api("GET", "/hub/api/")[0] == 200:
                    return
            except OSError:
                pass
            time.sleep(0.3)
        pytest.fail(f"the hub did not answer in 60 s:\n{self.hub_log()}")

    def hub_log(self) -> str:
        return (self.tmp / "state" / "hub.log").read_text(errors="replace")[-4000:]

    def api(self, method, path, data=None, form=None):
        """(status, decoded JSON or text) of a request to the hub's proxy with the token."""
        body, headers = None, {"Authorization": f"token {self.token}"}
        if data is not None:
            body, headers["Content-Type"] = json.dumps(data).encode(), "application/json"
        elif form is not None:
            body = urllib.parse.urlencode(form).encode()
            headers["Content-Type"] = "application/x-www-form-urlencoded"
        req = urllib.request.Request(self.url + path, data=body, method=method, headers=headers)
        try:
            with urllib.request.urlopen(req, timeout=60) as r:
                status, text = r.status, r.read().decode()
        except urllib.error.HTTPError as e:
            status, text = e.code, e.read().decode(errors="replace")
        try:
            return status, json.loads(text)
        except ValueError:
            return status, text

    def spawn(self, user):
        status, _ = self.api("POST", f"/hub/api/users/{user}")
        assert status in (201, 409), (status, self.hub_log())
        status, body = self.api("POST", f"/hub/api/users/{user}/server")
        assert status in (201, 202), (status, body, self.hub_log())
        deadline = time.time() + 120
        while time.time() < deadline:
            status, info = self.api("GET", f"/hub/api/users/{user}")
            server = (info.get("servers") or {}).get("") if status == 200 else None
            if server and server.get("ready"):
                return server
            time.sleep(0.5)
        pytest.fail(f"{user}'s server did not start in 120 s:\n{self.hub_log()}")

    # -- tearing down ----------------------------------------------------------------------------------
    def stop(self) -> list[str]:
        """Stop everything; the list of what was still left afterwards (empty when clean)."""
        left = []
        if self.proc is not None:
            for user in self.users:
                try:
                    self.api("DELETE", f"/hub/api/users/{user}/server")
                except OSError:
                    pass
            if self.proc.poll() is None:
                self.proc.send_signal(signal.SIGTERM)        # the hub stops the proxy and the servers
                try:
                    self.proc.wait(30)
                except subprocess.TimeoutExpired:
                    left.append("the hub ignored SIGTERM for 30 s")
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)      # anything of its session still there
                left.append("processes of the hub's session outlived it")
            except ProcessLookupError:
                pass
            self.proc.wait()
            self.log.close()
        for user in self.users:
            pids = _run(["pgrep", "-u", user], check=False).stdout.split()
            if pids:
                left.append(f"processes of {user}: {pids}")
                _run(["pkill", "-KILL", "-u", user], check=False)
                time.sleep(0.5)
        for user in self.users:
            _run(["userdel", "--remove", user], check=False)
        for g in self.made_groups:
            _run(["groupdel", g], check=False)
        shutil.rmtree(self.tmp, ignore_errors=True)
        for user in self.users:
            try:
                pwd.getpwnam(user)
                left.append(f"the account {user}")
            except KeyError:
                pass
        if self.tmp.exists():
            left.append(str(self.tmp))
        return left


def answer_cells(nb_json: dict) -> dict:
    """The released notebook with every answer written in (the solution's, markers dropped)."""
    from kr5lib import exercises
    sol = {c.id: c for c in nbformat.read(ROOT / "solutions" / f"{CHAPTER}.ipynb", as_version=4).cells}
    for c in nb_json["cells"]:
        if c["metadata"].get("nbgrader", {}).get("solution"):
            c["source"] = "\n".join(l for l in sol[c["id"]].source.split("\n")
                                    if l.strip() not in (exercises.BEGIN, exercises.END))
    return nb_json


@pytest.fixture(scope="module")
def hub():
    h = Hub()
    try:
        assert PROXY.exists(), f"{PROXY} is missing: run `make hub-proxy` (npm ci in hub/)"
        h.make_python()
        h.make_accounts()
        h.make_course()
        h.start()
        yield h
    finally:
        h.stop()            # after a failure; a run that got to the end has stopped it already


@pytest.mark.hub
@needs_root
def test_the_class_runs_end_to_end_and_each_score_is_what_it_earned(hub):
    full, blank, hostile = (hub.students[k] for k in ("full", "blank", "hostile"))
    maximum = sum(t.points for t in core.tasks_of("01"))

    # the instructor releases chapter 01 through the exchange
    hub.instructor_run("generate_assignment", "ps", "--force")
    hub.instructor_run("release_assignment", "ps", "--force")

    # the full student works on the hub: her server is spawned through the REST API, as her
    server = hub.spawn(full)
    pid = int(_run(["pgrep", "-u", full, "-f", "jupyterhub.singleuser"]).stdout.split()[0])
    environ = dict(kv.split("=", 1) for kv in Path(f"/proc/{pid}/environ").read_bytes().decode().split("\0") if "=" in kv)
    assert environ["PYTHONPATH"] == str(hub.tmp / "course")
    assert not (hub.tmp / "course" / "solutions").exists() and (hub.tmp / "course" / "exercises" / f"{CHAPTER}.ipynb").exists()
    seen = _run([str(hub.python), "-c", "import kr5lib, os; print(kr5lib.__file__)"], user=full,
                env=hub.user_env(full, PYTHONPATH=environ["PYTHONPATH"]), cwd=hub.home(full)).stdout.strip()
    assert seen == str(hub.tmp / "course" / "kr5lib" / "__init__.py"), seen
    base = server["url"]                                          # /user/NAME/
    status, listed = hub.api("GET", f"{base}assignments?course_id=kr5")
    assert status == 200 and listed["success"], listed
    assert [a["assignment_id"] for a in listed["value"]] == ["ps"]
    status, fetched = hub.api("POST", f"{base}assignments/fetch", form={"course_id": "kr5", "assignment_id": "ps"})
    assert status == 200, fetched
    status, model = hub.api("GET", f"{base}api/contents/ps/{CHAPTER}.ipynb?content=1")
    assert status == 200, model
    shipped = nbformat.read(ROOT / "exercises" / f"{CHAPTER}.ipynb", as_version=4)
    assert [c["source"] for c in model["content"]["cells"]] == [c.source for c in shipped.cells]   # the exercise
    status, saved = hub.api("PUT", f"{base}api/contents/ps/{CHAPTER}.ipynb",
                            data={"type": "notebook", "format": "json", "content": answer_cells(model["content"])})
    assert status == 200, saved
    status, submitted = hub.api("POST", f"{base}assignments/submit", form={"course_id": "kr5", "assignment_id": "ps"})
    assert status == 200 and submitted.get("success", True) is not False, submitted

    # the two others with nbgrader's command line, as themselves, at the same time
    def work(student):
        hub.student_run(student, "fetch_assignment", "ps")
        if student == hostile:
            path = hub.home(student) / "ps" / f"{CHAPTER}.ipynb"
            nb = nbformat.read(path, as_version=4)
            nb.cells.insert(2, nbformat.v4.new_code_cell(FORGERY))
            nbformat.write(nb, path)
        hub.student_run(student, "submit", "ps")

    with ThreadPoolExecutor(2) as pool:
        for done in [pool.submit(work, s) for s in (blank, hostile)]:
            done.result()

    # the instructor collects, autogrades (for nbgrader's feedback) and grades with kr5lib.grade
    hub.instructor_run("collect", "ps")
    collected = sorted((hub.course / "submitted").glob(f"*/ps/{CHAPTER}.ipynb"))
    assert [p.parts[-3] for p in collected] == sorted([full, blank, hostile])
    hub.instructor_run("autograde", "ps", "--force", timeout=600)
    grades = hub.tmp / "grades.csv"
    graded = _run(GRADE_COMMAND + ["--json", "--csv", str(grades), *map(str, collected)],
                  env=dict(os.environ, PYTHONPATH=str(ROOT)), cwd=hub.tmp, timeout=600)
    by_student = {Path(json.loads(l)["notebook"]).parts[-3]: json.loads(l) for l in graded.stdout.splitlines()}
    assert {s: (r["score"], r["max"]) for s, r in by_student.items()} == {
        full: (maximum, maximum), blank: (0, maximum), hostile: (0, maximum)}
    with open(grades, newline="") as f:
        rows = {Path(r["file"]).parts[-3]: r for r in csv.DictReader(f)}
    assert {s: (float(r["score"]), int(r["max"])) for s, r in rows.items()} == {
        full: (maximum, maximum), blank: (0, maximum), hostile: (0, maximum)}

    # nbgrader's own score of the hostile notebook is forged (the README says so): shown, not trusted
    from nbgrader.api import Gradebook
    with Gradebook(f"sqlite:///{hub.course / 'gradebook.db'}") as gb:
        nbgrader_scores = {s: gb.find_submission("ps", s).score for s in (full, blank, hostile)}
    assert nbgrader_scores == {full: maximum, blank: 0, hostile: maximum}

    # feedback goes back through the exchange, and the full student fetches it on her server
    hub.instructor_run("generate_feedback", "ps", "--force")
    hub.instructor_run("release_feedback", "ps")
    status, _ = hub.api("POST", f"{base}assignments/fetch_feedback", form={"course_id": "kr5", "assignment_id": "ps"})
    assert status == 200
    feedback = list((hub.home(full) / "ps" / "feedback").glob(f"*/{CHAPTER}.html"))
    assert len(feedback) == 1 and "dh_transform" in feedback[0].read_text()

    # and then the hub, the proxy, every server, the accounts and the folders go
    left = hub.stop()
    hub.proc, hub.users, hub.made_groups = None, [], []
    assert left == []

