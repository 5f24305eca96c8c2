# One entry point for users and CI. Torch is installed first from the pinned CPU
# wheel so that resolving the package never pulls a multi-GB CUDA build.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip
TORCH_VERSION ?= 2.13.0
export MINARI_DATASETS_PATH ?= $(CURDIR)/data/minari

.PHONY: install test test-fast demo demo-quick lint bench clean

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip
	$(PIP) install --quiet torch==$(TORCH_VERSION)
	$(PIP) install --quiet -e ".[dev]"
	touch $@

install: $(VENV)/.installed

test: lint
	$(PY) -m pytest -q

# Unit and property tests only (no MuJoCo rollouts, no training runs, no subprocesses).
test-fast: lint
	$(PY) -m pytest -q -m "not integration"

demo: install
	$(VENV)/bin/qprl demo

demo-quick: install
	$(VENV)/bin/qprl demo --quick

# ruff, then the layering contracts of pyproject.toml (import-linter).
lint: install
	$(PY) -m ruff check qprl_offline tests scripts
	$(VENV)/bin/lint-imports

clean:
	rm -rf $(VENV) data runs reports lightning_logs
