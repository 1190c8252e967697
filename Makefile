# hatsim — the two set-up commands of the README, plus benchmarks.
# Both `make demo` and `make test` create .venv if it is missing and are idempotent.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP_RUN := $(VENV)/.installed-run
STAMP_TEST := $(VENV)/.installed-test

.PHONY: demo test bench clean

$(BIN)/python:
	@command -v $(PYTHON) >/dev/null 2>&1 || { echo "need $(PYTHON) (set PYTHON=...)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP_RUN): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	@touch $@

$(STAMP_TEST): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	@touch $@ $(STAMP_RUN)

demo: $(STAMP_RUN)
	$(BIN)/hatsim paper --out out/paper
	$(BIN)/hatsim run examples/paper_80kmh.toml --out out/paper_timedomain
	$(BIN)/hatsim compare examples/etrailer_paper_hill.toml --out out/etrailer_compare
	@echo "demo outputs in out/"

test: $(STAMP_TEST)
	$(BIN)/python -m pytest -q -n 2

# the bytecode written first, as a pip-installed package has it (an editable install writes
# it on first import, unless PYTHONDONTWRITEBYTECODE is set): the start-up benchmarks time
# what a user's command costs, not the compilation of hatsim's sources
bench: $(STAMP_RUN)
	@$(BIN)/python -m compileall -q src/hatsim >/dev/null
	@for f in benchmarks/bench_*.py; do $(BIN)/python $$f || exit 1; done

clean:
	rm -rf out .pytest_cache
