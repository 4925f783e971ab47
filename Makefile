# Set-up and main job. `make report` and `make test` each create .venv when it is missing.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp

.PHONY: report test coverage lint typecheck format bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,viz,dev]'
	touch $(STAMP)

report: $(STAMP)
	$(BIN)/rrp-arm report --out out --force
	$(BIN)/python scripts/update_docs.py out

test: $(STAMP) lint typecheck
	$(BIN)/python -m pytest

coverage: $(STAMP)
	$(BIN)/python -m pytest --cov=rrp_arm --cov-report=term

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

typecheck: $(STAMP)
	$(BIN)/mypy

format: $(STAMP)
	$(BIN)/ruff check --fix .
	$(BIN)/ruff format .

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_forward_dynamics.py
	$(BIN)/python benchmarks/bench_batch.py
	$(BIN)/python benchmarks/bench_topp.py

clean:
	rm -rf $(VENV) out build *.egg-info
