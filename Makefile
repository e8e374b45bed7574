# Two set-up commands (README): `make run` and `make test`. Both install into .venv first.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: install run test lint bench frontend

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

# The dashboard: TypeScript compiled by tsc into frontend/dist, which the API serves.
FRONTEND_DIST := frontend/dist/index.html
$(FRONTEND_DIST): frontend/package-lock.json frontend/tsconfig.json frontend/build.mjs $(wildcard frontend/src/*.ts frontend/public/*)
	cd frontend && npm ci --no-audit --no-fund --loglevel=error && npm run --silent build

frontend: $(FRONTEND_DIST)

# The service on embedded defaults (SQLite, no broker server) at http://127.0.0.1:8000/
run: install frontend
	$(BIN)/mimiclab serve

test: install frontend
	$(BIN)/python -m pytest

lint: install
	$(BIN)/ruff check .

bench: install
	$(BIN)/python bench/physics.py
