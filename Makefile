# Two commands set a fresh machine up and check it: `make setup`, then `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup test lint bench demo

setup:
	command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON) (set PYTHON=...)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@echo "piprl is installed in $(VENV); run 'make test', or '$(BIN)/piprl --help'"

test: lint
	$(BIN)/python -m pytest -q

lint:
	$(BIN)/ruff check .

bench:
	for b in benchmarks/*.py; do $(BIN)/python $$b || exit 1; done
