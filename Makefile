# Each target builds .venv from nothing with the machine's python3.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
PYTEST_ARGS ?=

.PHONY: demo test lint test-under-load bench clean
$(VENV): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e '.[test]'
	touch $(VENV)

demo: $(VENV)
	$(BIN)/sleevelink demo --out out/demo --json out/demo/report.json

lint: $(VENV)
	$(BIN)/ruff check .

# a lint error fails the build before any test runs
test: lint
	$(BIN)/python -m pytest $(PYTEST_ARGS)

# the whole suite while one CPU-bound process per core runs throughout (started and killed
# by the script); PYTEST_ARGS selects tests as for `make test`
test-under-load: $(VENV)
	$(BIN)/python tests/under_load.py -- $(PYTEST_ARGS)

bench: $(VENV)
	$(BIN)/sleevelink bench edge --json out/bench/edge.json
	$(BIN)/sleevelink bench robots --json out/bench/robots.json
	$(BIN)/sleevelink bench recorder --json out/bench/recorder.json

clean:
	rm -rf $(VENV) out build *.egg-info
