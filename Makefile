# Two entry points for a fresh machine (see README.md):
#   make run   - set up a virtual environment and open the editor on the bundled samples
#   make test  - set up the same environment with the test extras and run every test
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

.PHONY: run test lint demo bench clean

$(BIN)/.stylecomp-installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

run: $(BIN)/.stylecomp-installed
	$(BIN)/stylecomp

demo: $(BIN)/.stylecomp-installed
	$(BIN)/stylecomp demo

test: $(BIN)/.stylecomp-installed
	PATH="$(abspath $(BIN)):$$PATH" scripts/test

# The checks CI runs besides the tests: ruff (lint and format), mypy on the engine, formats and
# session, and the import layers declared in pyproject.toml.
$(BIN)/.stylecomp-lint: $(BIN)/.stylecomp-installed
	$(BIN)/python -m pip install --quiet -e '.[test,lint]'
	touch $@

lint: $(BIN)/.stylecomp-lint
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/lint-imports

# The benchmark suite: prints its tables and rewrites docs/performance.md (benchmarks/run.py;
# BENCH_ARGS="--quick" or "--only bvh,engine" for less). The peers it compares against (pybvh,
# bvhio) are tried once; without them their columns say "not installed".
$(BIN)/.stylecomp-bench: $(BIN)/.stylecomp-installed
	-$(BIN)/python -m pip install --quiet -e '.[bench]'
	touch $@

bench: $(BIN)/.stylecomp-bench
	$(BIN)/python benchmarks/run.py $(BENCH_ARGS)

clean:
	rm -rf $(VENV) .pytest_cache .hypothesis
