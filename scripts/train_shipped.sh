#!/usr/bin/env bash
# Rebuild every shipped policy from nothing, stage by stage, in the order they were made:
# the skill trunk (from scratch), the skill policy, then location, strike and facing.
#
#   scripts/train_shipped.sh [RUNS_DIR]        (default runs/shipped)
#
# Each stage is one `padl train` run warm-started (--init) from the stage before it, with the
# recipe and sample count that made it: the last stage of each policy is its recipe in
# padl/recipes/, the earlier ones that recipe with the settings they differed in. The slim
# exports land in RUNS_DIR/policies/{skill,location,strike,facing}; compare them with the
# shipped ones by `padl eval task` (docs/evaluation.md). A stage already finished is skipped;
# one interrupted is resumed. About 100M samples in all: ~10 hours on a 2-core CPU. The recipe
# stages run the recipes' current update (256 environments; docs/scale.md, "The learning tax");
# the shipped policies were made with the earlier one (docs/training.md, "The shipped chain").
set -euo pipefail
RUNS=${1:-runs/shipped}
PADL=${PADL:-padl}
mkdir -p "$RUNS"

LOCO='clip_weights={"*": 0.05, walk: 1.0, jog: 1.0, run: 1.0, stealthy_walk: 1.0, zombie_walk: 1.0}'
RUN_W='clip_weights={"*": 0.05, jog: 1.0, run: 1.0, zombie_walk: 0.5, walk: 0.3, stealthy_walk: 0.3}'

stage() {  # stage NAME INIT SAMPLES padl-train-args...
  local name=$1 init=$2 samples=$3; shift 3
  local out=$RUNS/$name
  if [ -f "$out/.done" ]; then echo "== $name: done"; return; fi
  local from=()
  [ "$init" != "-" ] && from=(--init "$RUNS/$init")
  if [ -f "$out/model.pt" ]; then
    echo "== $name: resuming"
    $PADL train --out "$out" --resume --samples "$samples"
  else
    echo "== $name: training ($samples samples)"
    $PADL train --out "$out" --samples "$samples" "${from[@]}" "$@"
  fi
  touch "$out/.done"
}

# --- the skill trunk: from scratch to a policy that walks, jogs and runs
stage standing - 1000000 --task skill --set network.log_std=-4.6 --set env.rsi_prob=0.0
stage alive standing 2000000 --task skill --set network.log_std_lower_body=-4.6 --set env.rsi_prob=0.5 \
  --set reward.alive_bonus=0.05
stage legs alive 17410048 --task skill --set network.log_std_lower_body=-3.5 --set env.rsi_prob=0.5 \
  --set reward.alive_bonus=0.05
stage skill_lr2e5 legs 2500000 --task skill --set network.log_std_lower_body=-3.5 --set env.rsi_prob=0.5 \
  --set reward.alive_bonus=0.05
stage skill_long skill_lr2e5 6000000 --task skill --set network.log_std_lower_body=-3.5 --set env.rsi_prob=0.5 \
  --set reward.alive_bonus=0.05
stage skill_walk skill_long 10000000 --task skill --set network.log_std_lower_body=-3.5 --set reward.alive_bonus=0.05 \
  --set 'clip_weights={"*": 0.01, walk: 1.0}'
stage skill_loco_vel skill_walk 2922496 --task skill --set "$LOCO" --set network.log_std_lower_body=-3.5 \
  --set reward.alive_bonus=0.05 --set tracking.weight=0.5 --set tracking.anneal_samples=16000000 \
  --set tracking.scale=0.5 --set tracking.root_vel_weight=0.5 --set tracking.root_vel_scale=1.0
stage skill_loco skill_loco_vel 8000000 --task skill --set "$LOCO" --set network.log_std_lower_body=-3.5 \
  --set reward.alive_bonus=0.05 --set tracking.weight=1.0 --set tracking.anneal_samples=24000000 \
  --set tracking.scale=0.5 --set tracking.root_vel_weight=0.7
stage skill_run skill_loco 12000000 --recipe skill --set "$RUN_W" --set tracking.weight=0.7 --set snapshot_samples=0
# --- the shipped skill policy
stage skill skill_run 12000000 --recipe skill

# --- location
stage location skill_run 3500000 --recipe location

# --- strike
stage strike_first location 2000896 --recipe strike --set "$LOCO" --set env.rsi_prob=0.9 \
  --set tracking.weight=0.5 --set tracking.anneal_samples=16000000 --set snapshot_samples=0
stage strike_standing strike_first 1251328 --recipe strike --set "$LOCO" --set tracking.weight=0.375 \
  --set tracking.anneal_samples=12000000 --set snapshot_samples=0
stage strike strike_standing 2750464 --recipe strike

# --- facing (from a location policy of its own, made from the trunk)
stage location_steer skill_loco 3303424 --recipe location --set goal.block_angle_curriculum_samples=4000000
stage location_near location_steer 2500000 --recipe location --set goal.location_near_m=1.0 \
  --set goal.block_angle_deg=180 --set goal.block_angle_curriculum_samples=0
stage facing_first location_near 2500000 --recipe facing --set env.rsi_prob=0.9 --set tracking.weight=0.5 \
  --set tracking.anneal_samples=16000000 --set ppo.lr=5e-5 --set snapshot_samples=0
stage facing facing_first 1500000 --recipe facing

for task in skill location strike facing; do
  $PADL export "$RUNS/$task" --out "$RUNS/policies/$task" --json
done
