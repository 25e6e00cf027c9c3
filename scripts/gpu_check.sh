#!/usr/bin/env bash
# One prepared check for a GPU machine without network (docs/scale.md):
#
#   scripts/gpu_check.sh OUT_DIR
#
# Installs what the machine's Python lacks from the wheels in wheels/ (carried beside the tree,
# made by `make gpu-wheels` on a machine with network), then writes JSON lines to
# OUT_DIR/scale.jsonl: physics and training samples/s of mujoco_cpu on all cores with the CUDA
# learner (cpu and paper presets), and of the mjx backend at 1024, 4096 and 8192 environments
# (physics, then training with both presets; MuJoCo Warp's physics too where warp-lang is installed); then, with the minutes left of BUDGET_S (default 420), it
# continues training the shipped strike policy on the GPU learner and writes its slim export
# and its evaluation under the standard conditions to OUT_DIR.
set -uo pipefail
OUT=${1:?usage: scripts/gpu_check.sh OUT_DIR}
BUDGET_S=${BUDGET_S:-420}
START=$(date +%s)
left() { echo $(( BUDGET_S - ($(date +%s) - START) )); }
cd "$(dirname "$0")/.."
mkdir -p "$OUT"
PY=${PYTHON:-python3}
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}" XLA_PYTHON_CLIENT_PREALLOCATE=false OMP_NUM_THREADS=1

for module in mujoco mujoco.mjx yaml tqdm tensorboard imageio sentence_transformers; do
  if ! $PY -c "import $module" 2>/dev/null; then
    package=$module
    case $module in
      yaml) package=pyyaml;; sentence_transformers) package=sentence-transformers;; mujoco.mjx) package=mujoco-mjx;;
    esac
    $PY -m pip install --quiet --no-index --find-links wheels "$package" >>"$OUT/install.log" 2>&1 \
      || echo "{\"install\": \"$package\", \"ok\": false}" >>"$OUT/scale.jsonl"
  fi
done
$PY - <<'PY' >>"$OUT/scale.jsonl"
import json, os, torch
print(json.dumps({"cuda": torch.cuda.is_available(), "gpu": torch.cuda.get_device_name(0) if torch.cuda.is_available() else None,
                  "cores": os.cpu_count(), "torch": torch.__version__}))
PY

CORES=$($PY -c "import os; print(os.cpu_count())")
for preset in cpu paper; do
  timeout $(( $(left) > 60 ? 150 : 1 )) $PY benchmarks/thread_scaling.py --num-envs 1024 --seconds 5 \
    --train-samples 262144 --device cuda --preset $preset --threads "$CORES" >>"$OUT/scale.jsonl" 2>>"$OUT/errors.log"
done
# MJX on the GPU: physics and the environment step, then end-to-end training (first calls compile;
# JAX's persistent cache under PADL_CACHE_DIR keeps the programs for the runs after)
export PADL_CACHE_DIR="$OUT/cache"
for n in 1024 4096 8192; do
  timeout $(( $(left) > 60 ? 120 : 1 )) $PY -m padl bench sim --backend mjx --num-envs $n --seconds 5 --json \
    >>"$OUT/scale.jsonl" 2>>"$OUT/errors.log"
done
# MuJoCo Warp, where the machine's Python has warp-lang (its wheel is too big to carry)
if $PY -c "import warp" 2>/dev/null; then
  for n in 4096 8192; do
    timeout $(( $(left) > 60 ? 120 : 1 )) $PY -m padl bench sim --backend mjx:warp --num-envs $n --seconds 5 --json \
      >>"$OUT/scale.jsonl" 2>>"$OUT/errors.log"
  done
fi
for preset in cpu paper; do
  timeout $(( $(left) > 60 ? 120 : 1 )) $PY -m padl bench train --backend mjx --device cuda --num-envs 4096 \
    --samples 1048576 --preset $preset --json >>"$OUT/scale.jsonl" 2>>"$OUT/errors.log"
done

# the shipped strike policy, trained on with the GPU learner in the time left
T=$(( $(left) - 90 ))
if [ "$T" -gt 60 ]; then
  timeout "$T" $PY -m padl train --recipe strike --init padl/data/checkpoints/policies/strike --out "$OUT/strike_run" \
    --device cuda --num-envs 1024 --samples 100000000 --set snapshot_samples=0 >>"$OUT/train.log" 2>&1
  # timeout sends SIGTERM: the run saves its last iteration and stops (exit 143)
  if [ -f "$OUT/strike_run/model.pt" ]; then
    $PY -m padl export "$OUT/strike_run" --out "$OUT/strike" --json >>"$OUT/scale.jsonl" 2>>"$OUT/errors.log"
    for skill in "walk forward" "shield charge forward"; do
      $PY -m padl eval task --checkpoint "$OUT/strike" --start standing --skill-text "$skill" --episodes 32 --seed 0 \
        --device cuda --json >>"$OUT/eval.jsonl" 2>>"$OUT/errors.log"
    done
  fi
fi
echo "{\"wall_s\": $(( $(date +%s) - START ))}" >>"$OUT/scale.jsonl"
