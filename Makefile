# padl: `make demo` and `make test` each set up first (idempotent).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.padl-installed
export MUJOCO_GL ?= osmesa
# pytest-xdist processes for `make test`; each test file runs whole in one of them
TEST_WORKERS ?= 2

.PHONY: setup demo test bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt scripts/setup-system.sh
	bash scripts/setup-system.sh
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[test,mjx,warp]'
	touch $(STAMP)

demo: setup
	$(BIN)/padl play --script padl/control/data/demo.yaml --seed 0 --out outputs/demo.mp4 --json

test: setup
	$(BIN)/ruff check padl tests benchmarks scripts
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

bench: setup
	$(BIN)/python benchmarks/sim_throughput.py

clean:
	rm -rf $(VENV) outputs .pytest_cache padl.egg-info
