# Set-up and checks. `make demo` runs the default job; `make test` runs lint, format check and
# the test suite. Both create .venv (python3 -m venv) and install the package with its test
# extra, pinned by constraints.txt, the first time, and again only when pyproject.toml or
# constraints.txt changes (a stamp keyed on both files' contents). `make lock` refreshes
# constraints.txt from a fresh, unconstrained install.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
CONSTRAINTS := constraints.txt

# The default job: one operating point of the reference 8.2 cc pump, with its figures.
DEMO ?= $(BIN)/gpjax-pump simulate ref-8.2cc --speed-rpm 2000 --pressure-bar 150 --plot work/demo

DEPS_HASH := $(shell cat pyproject.toml $(CONSTRAINTS) | cksum | cut -d' ' -f1)
STAMP := $(VENV)/.installed-$(DEPS_HASH)

# `make lock` installs into this throw-away venv, never into $(VENV).
LOCK_VENV ?= .venv-lock
LOCK_HEADER := \# Versions the test suite passes with, for `make venv`: pip install -c constraints.txt -e ".[test]".\n\# pyproject.toml states lower bounds only; this file pins every installed distribution.\n\# Refreshed by `make lock` (a fresh venv without constraints, then pip freeze --exclude-editable).

.PHONY: all demo test venv lint format-check pytest clean-venv lock

all: test

venv: $(STAMP)

$(STAMP): pyproject.toml $(CONSTRAINTS)
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet -c $(CONSTRAINTS) -e ".[test]"
	@rm -f $(VENV)/.installed-*
	@touch $@

demo: venv
	$(DEMO)

lint: venv
	$(BIN)/ruff check .

format-check: venv
	$(BIN)/ruff format --check .

# pytest exits 5 when it collects no test; make propagates it as a failure.
# Two processes, the test files split by name: one process holding every compiled program of
# the suite passes the kernel's limit of memory maps (vm.max_map_count, 65530 by default), and
# XLA then dies compiling the next one (a segfault or an abort, seen near the end of the suite).
PYTEST_FIRST = $(sort $(wildcard tests/test_[a-h]*.py))
PYTEST_SECOND = $(sort $(filter-out $(PYTEST_FIRST),$(wildcard tests/test_*.py)))
pytest: venv
	$(BIN)/python -m pytest $(PYTEST_FIRST)
	$(BIN)/python -m pytest $(PYTEST_SECOND)

test: lint format-check pytest

clean-venv:
	rm -rf $(VENV)

# Newest versions pyproject.toml allows, resolved in a fresh venv without constraints; run the
# suite on them (make clean-venv test) before committing the new constraints.txt.
lock:
	rm -rf $(LOCK_VENV)
	$(PYTHON) -m venv $(LOCK_VENV)
	$(LOCK_VENV)/bin/python -m pip install --quiet -e ".[test]"
	printf '%b\n' '$(LOCK_HEADER)' > $(CONSTRAINTS).tmp
	$(LOCK_VENV)/bin/python -m pip freeze --exclude-editable >> $(CONSTRAINTS).tmp
	mv $(CONSTRAINTS).tmp $(CONSTRAINTS)
	rm -rf $(LOCK_VENV)
