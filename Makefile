# Bootstrap: everything lives in .venv, created from scratch with python3 -m venv + pip.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup run test bench clean

$(BIN)/explore: pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]"
	touch $(BIN)/explore

setup: $(BIN)/explore

# The main job: the default exploration plan, headless, writing results/ and a .rrd.
run: setup
	$(BIN)/explore run default --out results

test: setup
	$(BIN)/explore validate --all
	$(BIN)/python -m pytest

bench: setup
	$(BIN)/explore bench sim --json
	$(BIN)/explore bench sensor --json

clean:
	rm -rf $(VENV) results *.egg-info
