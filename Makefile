# SniffPath: `make run` starts the main job, `make test` runs the whole suite.
# Both create .venv and install on first use; they need only Python >= 3.11 (with its headers),
# a C compiler (the install builds planner/_tour_search.c and planner/_clearance.c) and make.

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
DATA_DIR ?= data
PYTEST_ARGS ?=

.PHONY: run test lint typecheck install bench clean

$(BIN)/python:
	$(PYTHON) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "SniffPath needs Python >= 3.11, found " + sys.version.split()[0])'
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml planner/_tour_search.c planner/_clearance.c | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

# The Khronos glTF validator (npm, pinned by its package-lock.json) checks the .glb
# export in tests/test_export_gltf.py; without npm the test skips, saying why.
GLTF_VALIDATOR := tools/gltf-validator/node_modules/.package-lock.json

$(GLTF_VALIDATOR): tools/gltf-validator/package.json tools/gltf-validator/package-lock.json
	@if command -v npm >/dev/null 2>&1; then \
		npm ci --prefix tools/gltf-validator --no-audit --no-fund --loglevel=error && touch $@; \
	else echo "npm not found: skipping the glTF validator (its test will be skipped)"; fi

install: $(STAMP) $(GLTF_VALIDATOR)

run: $(STAMP)
	$(BIN)/sniffpath run --data-dir $(DATA_DIR)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

typecheck: $(STAMP)
	$(BIN)/mypy

test: lint $(GLTF_VALIDATOR)
	$(BIN)/python -m pytest $(PYTEST_ARGS)

bench: $(STAMP)
	@for f in bench/bench_*.py; do echo "== $$f"; $(BIN)/python $$f || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache tools/gltf-validator/node_modules
