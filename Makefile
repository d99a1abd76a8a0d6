# Bootstrap: everything lives in .venv, created from scratch with python3 -m venv + pip.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: setup run test bench clean constraints

$(BIN)/explore: pyproject.toml constraints.txt
	$(PY) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[test]" -c constraints.txt
	touch $(BIN)/explore

setup: $(BIN)/explore

# The main job: the default exploration plan, headless, writing results/ and a .rrd.
run: setup
	$(BIN)/explore run default --out results

# ruff first (seconds; pyproject's [tool.ruff]), mypy (pyproject's [tool.mypy]), then every
# shipped file, then the suite
test: setup
	$(BIN)/ruff check .
	$(BIN)/mypy
	$(BIN)/explore validate --all
	$(BIN)/python -m pytest

bench: setup
	$(BIN)/explore bench sim --json
	$(BIN)/explore bench sensor --json

# After changing a dependency in pyproject.toml: install it, run the tests, then pin what was
# tested (every package of the venv but the project itself).
constraints: setup
	{ sed -n '1,2p' constraints.txt; $(BIN)/pip freeze --exclude-editable | sort -f; } > constraints.txt.new
	mv constraints.txt.new constraints.txt

clean:
	rm -rf $(VENV) results *.egg-info
