# Two commands for a newcomer:  `make run` (set up + main job)  and  `make test` (set up + tests).
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
export ANNY_CACHE_DIR ?= $(HOME)/.cache/anny
export RECON_CACHE_DIR ?= $(HOME)/.cache/recon

.PHONY: setup run test lint bench clean

$(BIN)/.installed: pyproject.toml scripts/setup.sh
	PYTHON=$(PYTHON) VENV=$(VENV) bash scripts/setup.sh
	touch $@

setup: $(BIN)/.installed

run: setup
	$(BIN)/recon-run

test: setup
	$(BIN)/python -m pytest -q

lint: setup
	$(BIN)/ruff check recon eval tests benchmarks

clean:
	rm -rf $(VENV) outputs multirun
