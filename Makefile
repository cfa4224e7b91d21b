# Origami Studio — `make run` starts the studio on the simulator, `make test` runs everything.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

KERNELS := $(VENV)/.kernels
# Options for `python -m app serve`: make run ARGS="--port 9000 --db /tmp/jobs.db"
ARGS ?=

.PHONY: run test quick lint typecheck unit bench kernels screenshots clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,dev]' --config-settings editable_mode=compat
	touch $(STAMP)

# The default robot's compiled kernels, built once after install and after edits of core/.
$(KERNELS): $(STAMP) $(shell find core -name '*.py')
	$(BIN)/python -m app kernels build
	touch $(KERNELS)

kernels: $(STAMP)
	$(BIN)/python -m app kernels build

run: $(KERNELS)
	$(BIN)/python -m app serve $(ARGS)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/lint-imports

typecheck: $(STAMP)
	$(BIN)/pyright

unit: $(KERNELS)
	$(BIN)/python -m pytest -q

test: lint typecheck unit

# The tests that start nothing (core and the pure app modules): a first answer in about a minute.
# `make test` is still the whole gate.
quick: $(KERNELS)
	$(BIN)/python -m pytest -q -m "not browser and not processes"

# The guide's pictures in docs/, taken by the browser tests (which otherwise save to tmp_path).
screenshots: $(KERNELS)
	ORIGAMI_SCREENSHOTS_DIR=$(CURDIR)/docs $(BIN)/python -m pytest -q tests/browser

bench: $(STAMP)
	$(BIN)/python benchmarks/ik_pick_and_place.py

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache .import_linter_cache
