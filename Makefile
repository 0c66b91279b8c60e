# The course's two commands:  make lab  (open the course)  and  make test  (run every test).
# Both create .venv and install environment.txt on first use; nothing is written outside this
# folder and the system temp directory.
PYTHON  ?= python3.11
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
PORT    ?= 8888

# Jupyter, IPython, matplotlib and pip keep their state here instead of the home folder.
export JUPYTER_CONFIG_DIR  := $(CURDIR)/.cache/jupyter/config
export JUPYTER_DATA_DIR    := $(CURDIR)/.cache/jupyter/data
export JUPYTER_RUNTIME_DIR := $(CURDIR)/.cache/jupyter/runtime
export IPYTHONDIR          := $(CURDIR)/.cache/ipython
export MPLCONFIGDIR        := $(CURDIR)/.cache/matplotlib
export PIP_CACHE_DIR       := $(or $(TMPDIR),/tmp)/kr5-olp-pip-cache
export XDG_CACHE_HOME      := $(CURDIR)/.cache/xdg
export XDG_CONFIG_HOME     := $(CURDIR)/.cache/xdg-config
export PYDEVD_DISABLE_FILE_VALIDATION := 1

NBGRADER_SERVER_EXTENSIONS := $(addprefix nbgrader.server_extensions.,formgrader assignment_list course_list validate_assignment)

ROOT_FLAG := $(if $(filter 0,$(shell id -u)),--allow-root,)

.PHONY: lab test install bench exercises site clean

# The system step, once, as root (Debian): apt-get install python3 make chromium bubblewrap util-linux
# (chromium for the browser checks of make test, bubblewrap for the sandbox of python -m kr5lib.grade).
install: $(STAMP)

$(STAMP): environment.txt pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "$(PYTHON) not found: install Python 3.11 or run make PYTHON=python3"; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	# nbgrader is there for instructors' command lines; its lab extensions stay off in the course's lab
	# (they look for an nbgrader course in the project and warn when there is none).
	$(BIN)/jupyter server extension disable --sys-prefix $(NBGRADER_SERVER_EXTENSIONS) >/dev/null 2>&1 \
	  || { echo "could not turn nbgrader's server extensions off"; exit 1; }
	$(BIN)/jupyter labextension disable --level=sys_prefix @jupyter/nbgrader >/dev/null 2>&1 \
	  || { echo "could not turn nbgrader's lab extension off"; exit 1; }
	@command -v bwrap >/dev/null || echo "note: bubblewrap (bwrap) is not installed: python -m kr5lib.grade will refuse to grade until it is (apt-get install bubblewrap)"
	touch $(STAMP)

# The whole project is the lab's root (notebooks/ and exercises/ side by side); the printed
# address opens the first chapter. Kernels talk to the server over CurveZMQ-encrypted sockets
# (their kernelspec supports it), the setting that ipykernel's "running over TCP without
# encryption" warning asks for. No news feed and no update check (jupyterlab-settings/overrides.json5):
# the lab asks nothing of the network.
LAB_FLAGS := --ServerApp.root_dir=$(CURDIR) --LabApp.default_url=/lab/tree/notebooks/00_introduction.ipynb \
	--KernelManager.transport_encryption=auto --LabApp.news_url=None \
	--LabApp.app_settings_dir=$(CURDIR)/jupyterlab-settings \
	--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate \
	--ip=127.0.0.1 --port=$(PORT) --no-browser $(ROOT_FLAG)

lab: $(STAMP)
	$(BIN)/jupyter lab $(LAB_FLAGS)

# Two workers, one per core of the machines the course is tested on; PYTEST_ARGS= runs them in one.
PYTEST_ARGS ?= -n 2

test: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python -m pytest $(PYTEST_ARGS)

bench: $(STAMP)
	for b in $(filter-out bench/timing.py,$(wildcard bench/*.py)); do $(BIN)/python $$b || exit 1; done

exercises: $(STAMP)
	$(BIN)/python -m kr5lib.exercises solutions exercises

site: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python -m kr5lib.site site

clean:
	rm -rf $(VENV) .cache site
