# One command each: `make run` sets up and runs the main job, `make test` sets up and runs the tests.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# Ray RLlib (train.py --backend rllib, tests/test_rllib.py) pins gymnasium==1.2.2, so it lives in a venv of its
# own: the main venv has no ray and gets the current gymnasium; `make test` runs tests/test_rllib.py in this one.
RLLIB_VENV ?= .venv-rllib
RLLIB_BIN := $(RLLIB_VENV)/bin
RLLIB_STAMP := $(RLLIB_VENV)/.installed

.PHONY: setup setup-rllib run run-rllib test test-fast bench lint typecheck docs docs-serve clean

setup: $(STAMP)

setup-rllib: $(RLLIB_STAMP)

# torch is installed first from its pinned CPU build (see README); the project's
# own range then accepts it instead of pulling a multi-GB CUDA build.
# Main venv: the env, the SB3 training stack, the test tools and Basilisk (the test oracle).
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet torch==2.13.0
	$(BIN)/python -m pip install --quiet -e ".[dev,bsk]"
	touch $(STAMP)

# RLlib venv: the training stack, Ray RLlib and the test runner.
$(RLLIB_STAMP): pyproject.toml
	$(PYTHON) -m venv $(RLLIB_VENV)
	$(RLLIB_BIN)/python -m pip install --quiet --upgrade pip
	$(RLLIB_BIN)/python -m pip install --quiet torch==2.13.0
	$(RLLIB_BIN)/python -m pip install --quiet -e ".[rllib,test]"
	touch $(RLLIB_STAMP)

run: setup
	$(BIN)/python train.py $(ARGS)

# train.py --backend rllib $(ARGS), in the RLlib venv
run-rllib: setup-rllib
	$(RLLIB_BIN)/python train.py --backend rllib $(ARGS)

# The whole suite: everything but tests/test_rllib.py in the main venv (no ray there, the current gymnasium),
# tests/test_rllib.py in the RLlib venv. The shape tests run a second time with numba's bounds checks on
# (into a fresh kernel cache, as the checks are compiled in): a kernel that reads past an array raises IndexError there.
test: setup setup-rllib
	$(BIN)/python -m pytest --ignore=tests/test_rllib.py
	NUMBA_BOUNDSCHECK=1 NUMBA_CACHE_DIR="$$(mktemp -d)" $(BIN)/python -m pytest -q -p no:cacheprovider tests/test_shapes.py
	$(RLLIB_BIN)/python -m pytest tests/test_rllib.py

test-fast: setup
	$(BIN)/python -m pytest -m "not slow" --ignore=tests/test_rllib.py

bench: setup
	$(BIN)/python bench/run.py
	$(BIN)/python docs/gen_benchmarks.py

# The documentation site (mkdocs.yml) into site/: the env cards regenerated from the envs, then a strict build
# (a broken link, a missing page or a docstring mkdocstrings cannot read is an error).
docs: setup
	$(BIN)/python docs/gen_env_cards.py
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

docs-serve: setup
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs serve

lint: setup
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

typecheck: setup
	$(BIN)/mypy

clean:
	rm -rf $(VENV) $(RLLIB_VENV) build site *.egg-info .pytest_cache .ruff_cache .hypothesis
