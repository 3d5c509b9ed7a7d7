# Two commands for users: `make train` (set up, then run the main job) and `make test`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python

$(PY):
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --upgrade pip
	$(PY) -m pip install torch==2.13.0
	$(PY) -m pip install -e ".[test,sb3]"

.PHONY: setup train test lint
setup: $(PY)

train: $(PY)
	$(PY) -m hrc_sim.train

test: $(PY)
	MUJOCO_GL=egl $(PY) -m pytest -q tests

lint: $(PY)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports
