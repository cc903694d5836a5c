# Two commands set a fresh machine up and check it: `make setup`, then `make test`.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup llvm browser test lint bench

setup: llvm browser
	command -v $(PYTHON) >/dev/null || { echo "need $(PYTHON) (set PYTHON=...)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	@echo "piprl is installed in $(VENV); run 'make test', or '$(BIN)/piprl --help'"

# Dr.Jit (Sionna RT's CPU backend) needs libLLVM 19; Debian's 14-16 crash it
llvm:
	@if ls /usr/lib/*/libLLVM.so.19* >/dev/null 2>&1; then echo "libLLVM 19 found"; \
	elif [ "$$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq libllvm19 >/dev/null; \
	else echo "Sionna RT needs libLLVM 19: run 'sudo apt-get install -y libllvm19'"; exit 1; fi

# the HTML report's test opens it in a real headless Chromium, driven by chromedriver (both from Debian)
browser:
	@if command -v chromedriver >/dev/null && { command -v chromium-headless-shell || command -v chromium; } >/dev/null; \
	then echo "Chromium and chromedriver found"; \
	elif [ "$$(id -u)" = 0 ]; then apt-get update -qq && apt-get install -y -qq chromium-headless-shell chromium-driver >/dev/null; \
	else echo "the HTML report's test needs Chromium: run 'sudo apt-get install -y chromium-headless-shell chromium-driver'"; fi

test: lint
	$(BIN)/python -m pytest -q

lint:
	$(BIN)/ruff check .

bench:
	for b in benchmarks/*.py; do case $$b in */side_by_side.py|*/compare_evaluations.py) ;; *) $(BIN)/python $$b || exit 1;; esac; done  # those two need something to compare
