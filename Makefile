# Two commands do all set-up on a fresh clone: `make run` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/paper

.PHONY: run sim test lint bench msgs clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[dev]'
	touch $(STAMP)

run: $(STAMP)  ## fly the paper mission on the node graph (lockstep sim time)
	$(BIN)/borea run sim --scenario config/scenarios/paper.yaml --out $(OUT)

sim: $(STAMP)  ## fly the paper mission in the batch simulator (no middleware)
	$(BIN)/borea sim --scenario config/scenarios/paper.yaml --out out/batch

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/borea bench

msgs: $(STAMP)  ## regenerate the DDS mirrors and the CMake list from the .msg definitions
	$(BIN)/python -m borea_msgs_schema.mirrorgen

clean:
	rm -rf $(VENV) out .pytest_cache
