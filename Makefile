# Quick start: `make run` starts the ground station, `make test` runs every test.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
TSTAMP  := $(VENV)/.installed-test

.PHONY: run test test-fast bench validate clean clean-cache browser postgres lint

$(BIN)/python:
	$(PY) -m venv $(VENV)
	$(BIN)/pip install -q --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/pip install -q -e .
	touch $@

$(TSTAMP): pyproject.toml $(STAMP)
	$(BIN)/pip install -q -e '.[test,bench]'
	$(BIN)/pip install -q --no-deps 'MAVProxy>=1.8'
	touch $@

# What a short command spends starting: the kernels `simulate` calls from Python, compiled ahead
# of time for this CPU (flight.native: it checks the digest of the sources they were compiled
# from, and rebuilds, clearing numba's JIT cache, only when one of those has changed; an edit
# elsewhere, a route, a test, the GUI, rebuilds nothing), and our sources' bytecode (Python would
# otherwise compile them at every start where PYTHONDONTWRITEBYTECODE is set).
PACKAGES := accel sim control telemetry flight validation server cli
NATIVE  := build/native/manifest.json

$(NATIVE): $(STAMP) FORCE
	@$(BIN)/python -m compileall -q $(PACKAGES)
	$(BIN)/python -m flight.native

FORCE:

run: $(STAMP) $(NATIVE)
	$(BIN)/airship-gs serve

test: $(TSTAMP) $(NATIVE)
	$(BIN)/python -m pytest -q

# the same without the long end-to-end tests (marked slow)
test-fast: $(TSTAMP) $(NATIVE)
	$(BIN)/python -m pytest -q -m "not slow"

bench: $(TSTAMP) $(NATIVE)
	$(BIN)/python -m bench.sim_speed
	$(BIN)/python -m bench.mission_speed
	$(BIN)/python -m bench.montecarlo_cluster
	$(BIN)/python -m bench.ws_fanout
	$(BIN)/python -m bench.logging_cost
	$(BIN)/python -m bench.csv_export
	$(BIN)/python -m bench.csv_export_pg
	$(BIN)/python -m bench.gui_frame_time
	$(BIN)/python -m bench.identify_speed
	$(BIN)/python -m bench.import_speed

validate: $(STAMP)
	$(BIN)/airship-gs validate --out out/validation

# Browser GUI: npm packages copied into web/vendor/ (served by the app), and Debian's chromium for its tests.
WEBSTAMP := web/vendor/.installed

$(WEBSTAMP): package.json package-lock.json
	npm ci --no-audit --no-fund --loglevel=error
	touch $@

browser:
	@command -v chromium >/dev/null || { apt-get update -qq && apt-get install -y -qq chromium; }

# Debian's PostgreSQL server: the database tests start a throwaway cluster of their own with it.
postgres:
	@ls /usr/lib/postgresql/*/bin/initdb >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq postgresql; }

run: $(WEBSTAMP)
test: $(WEBSTAMP) browser postgres
test-fast: $(WEBSTAMP) browser postgres
bench: $(WEBSTAMP) browser postgres

# ruff over the Python (pyproject.toml's [tool.ruff]), ESLint over the GUI's modules (eslint.config.js).
lint: $(TSTAMP) $(WEBSTAMP)
	$(BIN)/ruff check .
	npx --no-install eslint web/js

clean: clean-cache
	rm -rf $(VENV) out artifacts build

# numba's JIT cache of every kernel (flight.native clears it with a rebuild of the native kernels).
clean-cache:
	find $(PACKAGES) tests -name '*.nbi' -delete -o -name '*.nbc' -delete
