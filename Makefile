# Two commands for users: `make train` (set up, then run the main job) and `make test`.
# Setup installs every package at the version in the lock ($(LOCK)), whatever the registries
# serve that day; `make lock` regenerates it (README, "Install").
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
LOCK := requirements/lock-py311.txt
EXTRAS := --extra test --extra ray --extra sb3 --extra dev
COMPILE = $(PY) -m piptools compile --quiet --allow-unsafe --strip-extras --no-emit-index-url \
	--no-emit-find-links $(EXTRAS) -o $(LOCK) pyproject.toml requirements/lock.in
STAMP := $(VENV)/.installed-from-lock
LATEST := .venv-latest

# Exactly the lock (--no-deps), then the project itself; `pip check` fails if a locked version
# falls outside pyproject.toml's ranges or the lock misses a dependency.
$(STAMP): $(LOCK) pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --no-deps -r $(LOCK)
	$(PY) -m pip install -q --no-deps --no-build-isolation -e .
	$(PY) -m pip check
	touch $@

.PHONY: setup train test lint lock lock-upgrade test-latest
setup: $(STAMP)

train: $(STAMP)
	$(PY) -m hrc_sim.train

# The whole suite on pytest-xdist, one worker per CPU: worksteal gives each worker a contiguous
# half (a module's fixtures are built twice only where a cut falls inside it) and a worker that
# runs out takes over the tail of the other's queue. A run of a few files stays serial: a
# second worker costs its own imports (about 10 s of CPU).
XDIST := -n auto --dist worksteal
test: $(STAMP)
	MUJOCO_GL=egl $(PY) -m pytest -q $(XDIST) tests

lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports

# The lock again from pyproject.toml and requirements/lock.in, keeping every pin that still
# fits (after adding or removing a dependency) ...
lock: $(STAMP)
	$(COMPILE)

# ... or moving every package to the newest release allowed (then run the suite and
# regenerate the figures that moved).
lock-upgrade: $(STAMP)
	$(COMPILE) --upgrade

# The drift check: a throwaway venv with the newest releases pyproject.toml allows (torch stays
# the lock's CPU build), its versions in $(LATEST)/freeze.txt, then the suite.
test-latest:
	rm -rf $(LATEST)
	$(PYTHON) -m venv $(LATEST)
	grep '^torch==' $(LOCK) > $(LATEST)/torch.txt
	$(LATEST)/bin/python -m pip install -q -c $(LATEST)/torch.txt --upgrade \
		--upgrade-strategy eager -e ".[test,ray,sb3]"
	$(LATEST)/bin/python -m pip freeze --exclude-editable > $(LATEST)/freeze.txt
	MUJOCO_GL=egl $(LATEST)/bin/python -m pytest -q tests
