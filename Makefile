# Two entry points that work on a fresh machine with only Python and pip.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: run test lint bench clean

$(BIN)/invrecon: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	touch $@

run: $(BIN)/invrecon
	$(BIN)/invrecon solve cases/intersection_honda_crownvic.toml

test: $(BIN)/invrecon
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/pytest -n auto --dist loadfile

bench: $(BIN)/invrecon
	$(BIN)/python benchmarks/trajectory.py

clean:
	rm -rf $(VENV) build *.egg-info
