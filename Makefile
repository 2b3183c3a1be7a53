# Two commands for a fresh machine: `make serve` and `make test`.
# Both are idempotent: stamps under .venv/ skip work that is already done.
SHELL := /bin/bash
PY ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
PIP := $(BIN)/python -m pip
APT_PKGS := libusb-1.0-0 libgl1 libgomp1
APT_TEST_PKGS := chromium fonts-dejavu-core
FSUNAV_ARGS ?=

.PHONY: serve test lint bench clean-venv deps test-deps

serve: $(VENV)/.deps
	$(BIN)/fsunav serve $(FSUNAV_ARGS)

test: $(VENV)/.test-deps
	bash scripts/run_tests.sh

deps: $(VENV)/.deps
test-deps: $(VENV)/.test-deps

$(VENV)/.apt:
	@bash scripts/apt_install.sh $(APT_PKGS)
	@mkdir -p $(VENV) && touch $@

$(VENV)/.apt-test: $(VENV)/.apt
	@bash scripts/apt_install.sh $(APT_TEST_PKGS)
	@touch $@

$(VENV)/bin/python:
	$(PY) -m venv $(VENV) || python3 -m venv $(VENV)
	$(PIP) install -q --upgrade pip setuptools wheel

# torch first, pinned to the CPU build on this machine's disk; an unpinned
# torch would pull several GB of CUDA wheels.
$(VENV)/.deps: $(VENV)/bin/python $(VENV)/.apt pyproject.toml
	$(PIP) install -q "torch==2.13.0"
	$(PIP) install -q -e .
	@touch $@

$(VENV)/.test-deps: $(VENV)/.deps $(VENV)/.apt-test
	$(PIP) install -q -e ".[test]"
	@touch $@

lint: $(VENV)/.test-deps
	$(BIN)/ruff check navcore missions app tests benchmarks

bench: $(VENV)/.deps
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b; done

clean-venv:
	rm -rf $(VENV)
