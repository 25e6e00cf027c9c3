#!/usr/bin/env bash
# One prepared check for a GPU machine without network (docs/scale.md):
#
#   scripts/gpu_check.sh OUT_DIR
#
# Installs what the machine's Python lacks from the wheels in wheels/ (carried beside the tree,
# made by `make gpu-wheels` on a machine with network), then writes JSON lines to
# OUT_DIR/scale.jsonl: the mjx backend's physics at 8192 environments and end-to-end training on
# them (cpu and paper presets), physics and training samples/s of mujoco_cpu on all cores with the
# CUDA learner (both presets), mjx physics at 1024 and 4096 environments, and MuJoCo Warp's at 8192
# where warp-lang is installed: the figures of the goals first. With the time left of BUDGET_S
# (default 420) it continues training the shipped strike policy on the GPU learner, writes its slim
# export to OUT_DIR/strike and its evaluation under the standard conditions to OUT_DIR/eval.jsonl. OUT_DIR/steps.jsonl has each step's exit
# status and seconds, OUT_DIR/log.txt everything the steps printed to stderr.
#
# Settings (environment): BUDGET_S; DEVICE (the learner's device, default cuda); WHEELS (the
# wheel folder, default wheels); WORK (the JAX cache and the training run, default OUT_DIR/work);
# PYTHON (default python3); PRESETS (default "cpu paper"); MJX=0 leaves out the mjx steps;
# SMOKE=1 shrinks every step to seconds, for a rehearsal of the whole script on any machine (with
# DEVICE=cpu where there is no GPU).
set -uo pipefail
if [ $# -ne 1 ] || [ -z "$1" ]; then
  echo "padl: error: usage: scripts/gpu_check.sh OUT_DIR" >&2
  exit 2
fi
OUT=$1
BUDGET_S=${BUDGET_S:-420}
DEVICE=${DEVICE:-cuda}
PY=${PYTHON:-python3}
START=$(date +%s)
left() { echo $(( BUDGET_S - ($(date +%s) - START) )); }
cd "$(dirname "$0")/.."
WHEELS=${WHEELS:-wheels}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
WORK=${WORK:-$OUT/work}
mkdir -p "$WORK"
MJX=${MJX:-1} PRESETS=${PRESETS:-cpu paper}
if [ "${SMOKE:-0}" = 1 ]; then
  CPU_ENVS=8 CPU_SAMPLES=2048 MJX_ENVS="4" MJX_SAMPLES=512 TIMED_S=1 TRAIN_ENVS=8 EPISODES=1
  TRAIN_S=${TRAIN_S:-40} LIMIT_S=${LIMIT_S:-600}  # compiling MJX's step on a small CPU takes minutes
else
  CPU_ENVS=1024 CPU_SAMPLES=262144 MJX_ENVS="1024 4096 8192" MJX_SAMPLES=1048576 TIMED_S=5 TRAIN_ENVS=1024 EPISODES=32
fi
LIMIT_S=${LIMIT_S:-150}  # each benchmark's time limit
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}" XLA_PYTHON_CLIENT_PREALLOCATE=false OMP_NUM_THREADS=1
export TQDM_MININTERVAL=${TQDM_MININTERVAL:-5}  # progress bars in log.txt: a line every few seconds
export PADL_CACHE_DIR=${PADL_CACHE_DIR:-$WORK/cache}

# step [--always] NAME LIMIT_S FILE CMD...: runs CMD (its stdout appended to FILE, its stderr to log.txt)
# under a time limit, or, without --always, skips it when less than a minute of the budget is left;
# records it in steps.jsonl
step() {
  local always=0 name limit file begun rc
  if [ "$1" = --always ]; then always=1; shift; fi
  name=$1 limit=$2 file=$3
  shift 3
  if [ $always = 0 ] && [ "$(left)" -lt 60 ]; then
    echo "{\"step\": \"$name\", \"skipped\": \"budget\"}" >>"$OUT/steps.jsonl"
    return 1
  fi
  echo "== $name: $*" >>"$OUT/log.txt"
  begun=$(date +%s)
  timeout "$limit" "$@" >>"$file" 2>>"$OUT/log.txt"
  rc=$?
  echo "{\"step\": \"$name\", \"rc\": $rc, \"wall_s\": $(( $(date +%s) - begun ))}" >>"$OUT/steps.jsonl"
  return $rc
}

# what the machine's Python lacks (mujoco, mujoco-mjx, ...), from the carried wheels, into WORK/site
if ! $PY -c "import mujoco, mujoco.mjx, trimesh" 2>/dev/null && compgen -G "$WHEELS/*.whl" >/dev/null; then
  step install 120 "$OUT/log.txt" $PY -m pip install --no-index --no-deps --no-compile --no-cache-dir --quiet \
    --target "$WORK/site" "$WHEELS"/*.whl
  export PYTHONPATH="$PYTHONPATH:$WORK/site"  # the machine's own packages come first
fi
$PY - <<'PY' >>"$OUT/scale.jsonl" 2>>"$OUT/log.txt"
import contextlib, importlib, json, os, sys
import torch
found = {}
with contextlib.redirect_stdout(sys.stderr):  # what an import prints stays out of the JSON lines
    for module in ("mujoco", "mujoco.mjx", "jax", "warp", "yaml", "tqdm", "tensorboard", "imageio", "sentence_transformers"):
        try:
            found[module] = getattr(importlib.import_module(module), "__version__", "yes")
        except Exception as exc:
            found[module] = f"missing ({type(exc).__name__})"
print(json.dumps({"cuda": torch.cuda.is_available(), "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
                  "cores": os.cpu_count(), "torch": torch.__version__, "modules": found}))
PY
if ! $PY -c "import mujoco" 2>/dev/null; then
  why="mujoco cannot be imported: run make gpu-wheels on a machine with network and carry $WHEELS beside the tree"
  echo "{\"error\": \"$why\"}" >>"$OUT/scale.jsonl"
  echo "padl: error: $why" >&2
  exit 1
fi

CORES=$($PY -c "import os; print(os.cpu_count())")
BIG=${MJX_ENVS##* }  # the largest batch: its physics first, then training on it (one compiled step)
if [ "$MJX" = 1 ]; then
  step "mjx-sim-$BIG" $LIMIT_S "$OUT/scale.jsonl" $PY -m padl bench sim --backend mjx --num-envs $BIG \
    --seconds $TIMED_S --json
  for preset in $PRESETS; do
    step "mjx-train-$preset" $LIMIT_S "$OUT/scale.jsonl" $PY -m padl bench train --backend mjx --device "$DEVICE" \
      --num-envs $BIG --samples $MJX_SAMPLES --preset $preset --sim-seconds 0 --json
  done
fi
for preset in $PRESETS; do
  step "mujoco_cpu-$preset" $LIMIT_S "$OUT/scale.jsonl" $PY benchmarks/thread_scaling.py --num-envs $CPU_ENVS \
    --seconds $TIMED_S --train-samples $CPU_SAMPLES --device "$DEVICE" --preset $preset --threads "$CORES"
done
if [ "$MJX" = 1 ]; then
  for n in $MJX_ENVS; do
    [ "$n" = "$BIG" ] || step "mjx-sim-$n" $LIMIT_S "$OUT/scale.jsonl" $PY -m padl bench sim --backend mjx --num-envs $n \
      --seconds $TIMED_S --json
  done
  # MuJoCo Warp, where the machine's Python has warp-lang (its wheel is too big to carry)
  if $PY -c "import warp" 2>/dev/null; then
    step "mjx-warp-sim-$BIG" $LIMIT_S "$OUT/scale.jsonl" $PY -m padl bench sim --backend mjx:warp --num-envs $BIG \
      --seconds $TIMED_S --json
  fi
fi

# the shipped strike policy, trained on with the GPU learner in the time left; the limit's SIGTERM
# makes the run finish its iteration, save and stop (exit 143)
T=${TRAIN_S:-$(( $(left) - 120 ))}
if [ "$T" -gt 30 ]; then
  rm -rf "$WORK/strike_run"
  step strike-train $(( T + 30 )) "$OUT/scale.jsonl" timeout --preserve-status "$T" $PY -m padl train \
    --recipe strike --init padl/data/checkpoints/policies/strike --out "$WORK/strike_run" --device "$DEVICE" \
    --num-envs $TRAIN_ENVS --samples 100000000 --set snapshot_samples=0 --json
  if [ -f "$WORK/strike_run/model.pt" ]; then
    rm -rf "$OUT/strike"
    step --always strike-export 60 "$OUT/scale.jsonl" $PY -m padl export "$WORK/strike_run" --out "$OUT/strike" --json
    for skill in "walk forward" "run forward" "shield charge forward"; do
      step --always "strike-eval" 120 "$OUT/eval.jsonl" $PY -m padl eval task --checkpoint "$OUT/strike" \
        --start standing --skill-text "$skill" --episodes $EPISODES --seed 0 --device "$DEVICE" --json
    done
  fi
fi
echo "{\"wall_s\": $(( $(date +%s) - START ))}" >>"$OUT/scale.jsonl"
