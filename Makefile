# padl: `make demo` and `make test` each set up first (idempotent).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.padl-installed
export MUJOCO_GL ?= osmesa
# pytest-xdist processes for `make test`; each test file runs whole in one of them
TEST_WORKERS ?= 2

# `make gpu-wheels`: what scripts/gpu_check.sh installs on a GPU machine without network whose
# Python (GPU_PYTHON, x86-64 Linux) has torch, jax and the rest but no MuJoCo; versions from constraints.txt
GPU_PYTHON ?= 3.12
GPU_WHEELS := mujoco-core mujoco-mjx trimesh glfw PyOpenGL

.PHONY: setup demo test bench clean gpu-wheels

setup: $(STAMP)

$(STAMP): pyproject.toml constraints.txt scripts/setup-system.sh
	bash scripts/setup-system.sh
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -c constraints.txt -e '.[test,mjx,warp]'
	touch $(STAMP)

demo: setup
	$(BIN)/padl play --script padl/control/data/demo.yaml --scene padl/data/scenes/demo.yaml --seed 0 \
	  --out outputs/demo.mp4 --json

test: setup
	$(BIN)/ruff check padl tests benchmarks scripts
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

bench: setup
	$(BIN)/python benchmarks/sim_throughput.py

gpu-wheels: setup
	rm -rf wheels && $(BIN)/python -m pip download --quiet --no-deps --only-binary=:all: -c constraints.txt \
	  --python-version $(GPU_PYTHON) --implementation cp --platform manylinux_2_28_x86_64 \
	  --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 \
	  -d wheels $(GPU_WHEELS)
	du -sh wheels

clean:
	rm -rf $(VENV) outputs .pytest_cache padl.egg-info
