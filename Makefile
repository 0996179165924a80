# One command each: `make run` sets up and runs the main job, `make test` sets up and runs the tests.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: setup run test test-fast bench lint typecheck clean

setup: $(STAMP)

# torch is installed first from its pinned CPU build (see README); the project's
# own range then accepts it instead of pulling a multi-GB CUDA build. The rllib extra (Ray RLlib,
# for train.py --backend rllib and tests/test_rllib.py) comes too; the default SB3 path never imports it.
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -e ".[dev,bsk,rllib]"
	touch $(STAMP)

run: setup
	$(BIN)/python train.py $(ARGS)

# The shape tests run a second time with numba's bounds checks on (into a fresh kernel cache, as
# the checks are compiled in): a kernel that reads past an array raises IndexError there.
test: setup
	$(BIN)/python -m pytest
	NUMBA_BOUNDSCHECK=1 NUMBA_CACHE_DIR="$$(mktemp -d)" $(BIN)/python -m pytest -q -p no:cacheprovider tests/test_shapes.py

test-fast: setup
	$(BIN)/python -m pytest -m "not slow"

bench: setup
	$(BIN)/python bench/run.py

lint: setup
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

typecheck: setup
	$(BIN)/mypy

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache .hypothesis
