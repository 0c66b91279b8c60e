"""JupyterHub for a class on one machine: local system users, nbgrader's exchange, the course's lab.

Run from the instructor's checkout (docs/class.md says how to set it up)::

    make hub-proxy                                   # npm ci: configurable-http-proxy into hub/node_modules
    .venv/bin/jupyterhub -f hub/jupyterhub_config.py

Students log in with their system account and password (PAM); members of the student group and the
instructor group may log in, members of the instructor group are the hub's admins. Each student's
server runs as that user (LocalProcessSpawner) from the venv the hub runs in, imports kr5lib from
the student copy of the course (``make hub-course``: the repository without solutions/), and has
nbgrader's assignment list on, with the exchange and course id of ``KR5_HUB_NBGRADER``'s folder.

Every setting that differs from one machine to another is an environment variable:

====================  =====================================================  ======================
variable              what                                                   default
====================  =====================================================  ======================
KR5_HUB_IP            the address students connect to                        all addresses
KR5_HUB_PORT          its port                                               8000
KR5_HUB_STATE         the hub's database, cookie secret and proxy pid        /srv/kr5-hub
KR5_HUB_COURSE        the student copy of the course (no solutions/)         /srv/kr5-course
KR5_HUB_NBGRADER      the folder of the students' nbgrader_config.py         /srv/kr5-hub/nbgrader
KR5_HUB_STUDENTS      the group of the students                              kr5-students
KR5_HUB_INSTRUCTORS   the group of the instructors                           kr5-instructors
KR5_HUB_API_TOKEN     a token for scripts (the service kr5-admin), if set    none
KR5_HUB_PYTHON        the Python of the students' servers (every account     the hub's
                      must be able to run it and read its packages)
KR5_HUB_INTERNAL      first of two loopback ports (hub API, proxy API)       8081
KR5_HUB_SSL_CERT/KEY  TLS certificate and key (use them on any real network)  none
====================  =====================================================  ======================
"""
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
c = get_config()  # noqa: F821 (given by JupyterHub)
env = os.environ.get

state = Path(env("KR5_HUB_STATE", "/srv/kr5-hub"))
course = Path(env("KR5_HUB_COURSE", "/srv/kr5-course"))
nbgrader_dir = Path(env("KR5_HUB_NBGRADER", str(state / "nbgrader")))
internal = int(env("KR5_HUB_INTERNAL", "8081"))

# -- where the hub listens, and its state ------------------------------------------------------------
c.JupyterHub.ip = env("KR5_HUB_IP", "")
c.JupyterHub.port = int(env("KR5_HUB_PORT", "8000"))
if env("KR5_HUB_SSL_CERT"):
    c.JupyterHub.ssl_cert = env("KR5_HUB_SSL_CERT")
    c.JupyterHub.ssl_key = env("KR5_HUB_SSL_KEY")
c.JupyterHub.hub_ip = "127.0.0.1"
c.JupyterHub.hub_port = internal
c.JupyterHub.db_url = f"sqlite:///{state / 'jupyterhub.sqlite'}"
c.JupyterHub.cookie_secret_file = str(state / "jupyterhub_cookie_secret")

# -- the proxy: configurable-http-proxy from the npm registry, pinned in hub/package-lock.json ---------
c.ConfigurableHTTPProxy.command = [str(HERE / "node_modules" / ".bin" / "configurable-http-proxy")]
c.ConfigurableHTTPProxy.api_url = f"http://127.0.0.1:{internal + 1}"
c.ConfigurableHTTPProxy.pid_file = str(state / "jupyterhub-proxy.pid")
c.ConfigurableHTTPProxy.should_start = True

# -- who may log in: local system users of two groups ----------------------------------------------
c.JupyterHub.authenticator_class = "pam"
c.LocalAuthenticator.allowed_groups = {env("KR5_HUB_STUDENTS", "kr5-students"), env("KR5_HUB_INSTRUCTORS", "kr5-instructors")}
c.PAMAuthenticator.admin_groups = {env("KR5_HUB_INSTRUCTORS", "kr5-instructors")}
c.LocalAuthenticator.create_system_users = False      # accounts are made by the instructor (docs/class.md)

if env("KR5_HUB_API_TOKEN"):
    c.JupyterHub.services = [{"name": "kr5-admin", "api_token": env("KR5_HUB_API_TOKEN")}]
    c.JupyterHub.load_roles = [{"name": "kr5-admin", "services": ["kr5-admin"],
                                "scopes": ["admin:users", "admin:servers", "access:servers", "list:users"]}]

# -- each student's server -------------------------------------------------------------------------
c.JupyterHub.spawner_class = "localprocess"
c.Spawner.cmd = [env("KR5_HUB_PYTHON", sys.executable), "-m", "jupyterhub.singleuser"]
c.Spawner.default_url = "/lab"
c.Spawner.notebook_dir = "~"
c.Spawner.args = [
    # the assignment list (fetch, submit, feedback) on whatever `make install` left
    '--ServerApp.jpserver_extensions={"nbgrader.server_extensions.assignment_list": True}',
    # kernels over encrypted sockets, and a lab that asks nothing of the network (as `make lab`)
    "--KernelManager.transport_encryption=auto",
    "--LabApp.news_url=None",
    "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
    f"--LabApp.app_settings_dir={course / 'jupyterlab-settings'}",
]
c.Spawner.environment = {
    "PYTHONPATH": str(course),                        # kr5lib from the student copy, not the instructor's
    "JUPYTER_CONFIG_PATH": str(nbgrader_dir),         # nbgrader_config.py: the exchange and the course id
    "MPLBACKEND": "module://matplotlib_inline.backend_inline",
    "PYDEVD_DISABLE_FILE_VALIDATION": "1",
}
# LocalProcessSpawner does not enforce memory: docs/class.md sizes the machine for the class instead
c.Spawner.start_timeout = 120
c.Spawner.http_timeout = 120
c.JupyterHub.shutdown_on_logout = False
# servers left idle are not culled here: a class is short; see docs/class.md for jupyterhub-idle-culler
