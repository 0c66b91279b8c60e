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

# nbgrader's parts a student does not use in the course's lab: the instructor's (formgrader, course list,
# create assignment) and validate (the check cells already say what passes). The assignment list, with
# which a student fetches and submits through the exchange an nbgrader_config.py names, stays on.
NBGRADER_SERVER_OFF := $(addprefix nbgrader.server_extensions.,formgrader course_list validate_assignment)
NBGRADER_LAB_OFF    := $(addprefix @jupyter/nbgrader:,formgrader course-list create-assignment validate-assignment)

HUB_PROXY    := hub/node_modules/.bin/configurable-http-proxy

ROOT_FLAG := $(if $(filter 0,$(shell id -u)),--allow-root,)

.PHONY: lab test install bench exercises site clean hub-proxy hub-course

# The system step, once, as root (Debian): apt-get install python3 make chromium bubblewrap util-linux
# (chromium for the browser checks of make test, bubblewrap for the sandbox of python -m kr5lib.grade).
install: $(STAMP)

$(STAMP): environment.txt pyproject.toml
	@command -v $(PYTHON) >/dev/null || { echo "$(PYTHON) not found: install Python 3.11 or run make PYTHON=python3"; exit 1; }
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r environment.txt
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(BIN)/jupyter server extension disable --sys-prefix $(NBGRADER_SERVER_OFF) >/dev/null 2>&1 \
	  || { echo "could not turn nbgrader's instructor server extensions off"; exit 1; }
	$(BIN)/jupyter server extension enable --sys-prefix nbgrader.server_extensions.assignment_list >/dev/null 2>&1 \
	  || { echo "could not turn nbgrader's assignment list on"; exit 1; }
	# (a venv installed before kept the whole lab extension off and locked)
	$(BIN)/jupyter labextension unlock --level=sys_prefix @jupyter/nbgrader >/dev/null 2>&1 \
	  && $(BIN)/jupyter labextension enable --level=sys_prefix @jupyter/nbgrader >/dev/null 2>&1 \
	  && $(BIN)/jupyter labextension disable --level=sys_prefix $(NBGRADER_LAB_OFF) >/dev/null 2>&1 \
	  && $(BIN)/jupyter labextension lock --level=sys_prefix $(NBGRADER_LAB_OFF) >/dev/null 2>&1 \
	  || { echo "could not turn nbgrader's instructor lab plugins off"; exit 1; }
	@command -v bwrap >/dev/null || echo "note: bubblewrap (bwrap) is not installed: python -m kr5lib.grade will refuse to grade until it is (apt-get install bubblewrap)"
	touch $(STAMP)

# The lab's root is the student's working folder $(WORK) (git-ignored): copies of notebooks/ and
# exercises/ made on the first start and kept on later ones (kr5lib/lab.py says how a new version of
# the course comes in), so that nothing the lab saves reaches a file of the course. The printed
# address opens the first chapter. Kernels talk to the server over CurveZMQ-encrypted sockets
# (their kernelspec supports it), the setting that ipykernel's "running over TCP without
# encryption" warning asks for. No news feed and no update check (jupyterlab-settings/overrides.json5):
# the lab asks nothing of the network.
WORK ?= work
LAB_FLAGS := --ServerApp.root_dir=$(abspath $(WORK)) --LabApp.default_url=/lab/tree/notebooks/00_introduction.ipynb \
	--KernelManager.transport_encryption=auto --LabApp.news_url=None \
	--LabApp.app_settings_dir=$(CURDIR)/jupyterlab-settings \
	--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate \
	--ip=127.0.0.1 --port=$(PORT) --no-browser $(ROOT_FLAG)

lab: $(STAMP)
	$(BIN)/python -m kr5lib.lab $(WORK)
	$(BIN)/jupyter lab $(LAB_FLAGS)

# Two workers, one per core of the machines the course is tested on; PYTEST_ARGS= runs them in one.
PYTEST_ARGS ?= -n 2

test: $(STAMP) $(HUB_PROXY)
	MPLBACKEND=Agg $(BIN)/python -m pytest $(PYTEST_ARGS)

bench: $(STAMP)
	for b in $(filter-out bench/timing.py,$(wildcard bench/*.py)); do $(BIN)/python $$b || exit 1; done

exercises: $(STAMP)
	$(BIN)/python -m kr5lib.exercises solutions exercises

site: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python -m kr5lib.site site

clean:
	rm -rf $(VENV) .cache site

# The class on a JupyterHub (docs/class.md). hub-proxy: configurable-http-proxy, pinned in
# hub/package-lock.json, into hub/node_modules (npm ci). hub-course: the course as students get it, in
# COURSE_DEST: the files below and nothing else (no solutions/, no tests/); .dockerignore lets the
# image see the same list (tests/test_hub.py holds the two together).
COURSE_FILES := README.md pyproject.toml environment.txt kr5lib meshes notebooks exercises jupyterlab-settings docs
COURSE_DEST  ?= /srv/kr5-course

hub-proxy: $(HUB_PROXY)

$(HUB_PROXY): hub/package.json hub/package-lock.json
	@command -v npm >/dev/null || { echo "npm not found: apt-get install nodejs npm"; exit 1; }
	cd hub && npm ci --no-audit --no-fund --loglevel=error
	touch $@

hub-course:
	rm -rf $(COURSE_DEST).new && mkdir -p $(COURSE_DEST).new
	tar -c --exclude=__pycache__ --exclude=.ipynb_checkpoints --exclude='*.egg-info' $(COURSE_FILES) | tar -x -C $(COURSE_DEST).new
	chmod -R a+rX,go-w $(COURSE_DEST).new
	rm -rf $(COURSE_DEST) && mv $(COURSE_DEST).new $(COURSE_DEST)
