# Two set-up commands (README): `make run` and `make test`. Both install into .venv first.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install run prereqs test lint bench frontend warp-parity api-types

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# The dashboard: TypeScript + preact bundled by Vite into frontend/dist, which the API serves at /.
FRONTEND_DIST := frontend/dist/index.html
FRONTEND_SRC := $(shell find frontend/src -type f 2>/dev/null)
frontend/node_modules/.package-lock.json: frontend/package-lock.json
	cd frontend && npm ci --no-audit --no-fund --loglevel=error

$(FRONTEND_DIST): frontend/node_modules/.package-lock.json frontend/tsconfig.json frontend/vite.config.ts frontend/index.html $(FRONTEND_SRC)
	cd frontend && npm run --silent build

frontend: $(FRONTEND_DIST)

# The service on embedded defaults (SQLite, no broker server) at http://127.0.0.1:8000/
run: install frontend
	$(BIN)/mimiclab serve

# The system packages the tests need (README, Quick start), named in one line when missing
prereqs:
	@PYTHON=$(PYTHON) scripts/check_prereqs.sh

# vitest (the dashboard's data transforms), then pytest (its browser tests included) with its
# own throwaway PostgreSQL and Redis unless MIMICLAB_TEST_PG / MIMICLAB_TEST_REDIS name servers
test: prereqs install frontend
	cd frontend && npx vitest run
	$(BIN)/python -m pytest

lint: install
	$(BIN)/ruff check .

bench: install
	$(BIN)/python bench/physics.py

# MuJoCo Warp against MuJoCo C on the humanoid, on Warp's CPU device (the GPU path's physics
# without a GPU; compiles Warp's kernels on first use, about 2 minutes here)
# The dashboard's TypeScript types of the API, generated from its OpenAPI document (commit the
# result; tests/backend/test_api_types.py fails when it no longer matches the API)
api-types: install frontend/node_modules/.package-lock.json
	$(BIN)/python -m backend.openapi frontend/openapi.json
	cd frontend && npx --no-install openapi-typescript openapi.json -o src/api-types.ts
	rm frontend/openapi.json

warp-parity: install
	$(BIN)/python -m pip install --quiet -e '.[gpu]'
	$(BIN)/python bench/warp_parity.py
