# polar-tidy: `make tidy` runs the main job, `make test` runs the tests; both do all set-up.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/tidy

.PHONY: setup tidy test test-slow lint clean sysdeps

setup: sysdeps $(STAMP)

# open3d needs libusb-1.0-0 at import time.
sysdeps:
	@./.ci/sysdeps.sh

$(STAMP): pyproject.toml
	@test -d $(VENV) || $(PY) -m venv $(VENV)
	@$(BIN)/pip install -q --upgrade pip >/dev/null
	@$(BIN)/pip install -q -e '.[dev]'
	@touch $(STAMP)

tidy: setup
	@$(BIN)/polar tidy --seed 0 --out $(OUT)

test: setup
	@$(BIN)/python -m pytest -q -n 2 --dist loadfile

test-slow: setup
	@$(BIN)/python -m pytest -q -m slow

lint: setup
	@$(BIN)/ruff check executive skills placer_core worlds tests
	@$(BIN)/mypy executive skills placer_core worlds

clean:
	rm -rf $(VENV) out .pytest_cache
