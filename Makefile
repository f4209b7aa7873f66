# One entry point for users and CI. Every target installs what it needs into .venv first.
SHELL := /bin/bash
.DEFAULT_GOAL := help

ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
VENV := $(ROOT)/.venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
PYTHON ?= python3
# The experiments are not installed (pyproject installs only horde): every recipe finds them
# in the checkout, whatever directory make was started from.
export PYTHONPATH := $(ROOT)$(if $(PYTHONPATH),:$(PYTHONPATH))
# make's runs write the committed data and figures; a run started by hand writes under
# ./horde-runs/ instead (experiments/paths.py).
export HORDE_RUNS_DIR := $(ROOT)/data
export HORDE_FIGURES_DIR := $(ROOT)/figures

.PHONY: help venv test test-slow lint typecheck pytest figures data paper bench clean

help:  ## list the targets
	@grep -hE '^[a-z0-9_-]+:.*##' $(MAKEFILE_LIST) | sed 's/:.*##/\t/'

$(STAMP): $(ROOT)/pyproject.toml
	@$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "horde needs Python >= 3.11, found " + sys.version.split()[0])'
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '$(ROOT)[dev]'
	touch $(STAMP)

venv: $(STAMP)  ## create .venv and install horde with its dev extras

lint: $(STAMP)  ## ruff lint and format check
	$(VENV)/bin/ruff check $(ROOT)
	$(VENV)/bin/ruff format --check $(ROOT)

typecheck: $(STAMP)  ## mypy over horde/ and experiments/
	cd $(ROOT) && $(VENV)/bin/mypy

# pytest-xdist spreads the tests over the machine's cores (-n auto); PYTEST_WORKERS=0 runs them in
# this process alone, e.g. to debug one.
PYTEST_WORKERS ?= auto
pytest: $(STAMP)  ## the test suite alone, on every core (without the tests marked slow: make test-slow)
	cd $(ROOT) && $(PY) -m experiments.common.kernels > /dev/null  # compile once, not per worker
	cd $(ROOT) && $(PY) -m pytest -q -m "not slow" -n $(PYTEST_WORKERS)

test-slow: $(STAMP)  ## the tests marked slow (minutes each; CI runs them after make test)
	cd $(ROOT) && $(PY) -m pytest -q -m slow

test: lint typecheck pytest  ## everything CI checks: ruff, mypy, pytest

include $(ROOT)/experiments/experiments.mk
-include $(ROOT)/robustness.mk

bench: $(STAMP)  ## speed benchmarks (pytest-benchmark); writes data/bench/ and paper/benchmarks.md
	mkdir -p $(ROOT)/data/bench
	cd $(ROOT) && $(PY) -m pytest benchmarks -q --benchmark-enable --benchmark-only \
	  --benchmark-columns=min,median,ops --benchmark-json=$(ROOT)/data/bench/bench.json -p no:cacheprovider
	cd $(ROOT) && $(PY) -m experiments.benchmarks
	cd $(ROOT) && $(PY) -m benchmarks.large_log  # a 6.18 M-row log's replay: time and peak memory

# Only what `make figures` regenerates. Never data/raw/ (the real robot log, an input) and
# never replay outputs (horde-replay/, data/replay/): those are users' own results.
# Each experiment target <name> writes data/<name>/ (experiments/experiments.mk), but not the
# long studies' data (curiosity, curiosity_introspective, behaviour_regimes and experiments.mk's
# LONG_STUDIES), which make <name>_study makes (make figures only draws from it).
STUDIES := curiosity curiosity_introspective behaviour_regimes $(LONG_STUDIES)
GENERATED := $(addprefix $(ROOT)/data/,$(filter-out $(STUDIES),$(FIGURE_TARGETS))) \
  $(ROOT)/data/results.json $(addprefix $(ROOT)/data/,$(addsuffix /figures.done,$(STUDIES)))
clean:  ## remove what make figures regenerates (keeps .venv, data/raw/, the long studies' data and replay outputs)
	rm -rf $(GENERATED)
	rm -f $(ROOT)/figures/*.pdf $(ROOT)/figures/*.png
