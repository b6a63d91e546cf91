# Quick start: `make bench` (quick benchmark -> leaderboard/) and `make test`.
PYTHON ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: venv bench test lint clean-venv

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -c constraints.txt -e ".[all]"
	touch $(STAMP)

venv: $(STAMP)

bench: $(STAMP)
	MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa $(BIN)/pszoo bench benchmarks/configs/quick.yaml
	MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa $(BIN)/pszoo leaderboard

test: $(STAMP)
	MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa $(BIN)/python -m pytest -n 2 -q

lint: $(STAMP)
	$(BIN)/ruff check .

clean-venv:
	rm -rf $(VENV)
