#!/usr/bin/env bash
# Rebuild every shipped policy from nothing, stage by stage, in the order they were made:
# the skill trunk (from scratch), the skill policy, then location, strike and facing.
#
#   scripts/train_shipped.sh [RUNS_DIR [STAGE ...]]     (default runs/shipped, every stage)
#
# Named stages run alone, in the script's order (e.g. `scripts/train_shipped.sh runs/shipped
# strike_c1`: one campaign stage). An init may be a snapshot of a stage (STAGE/snapshots/SAMPLES).
# Each stage is one `padl train` run warm-started (--init) from the stage before it, with the
# recipe and sample count that made it: the last stage of each policy is its recipe in
# padl/recipes/, the earlier ones that recipe with the settings they differed in. The slim
# exports land in RUNS_DIR/policies/{skill,location,strike,facing}; compare them with the
# shipped ones by `padl eval task` (docs/evaluation.md). A stage already finished is skipped;
# one interrupted (a killed process, a restarted machine) resumes from its last checkpoint. A
# stage that has not started and whose init run is gone starts from a committed policy instead
# (padl/data/checkpoints/policies/TASK, a slim export: its value network and discriminator start
# fresh while the policy waits ppo.policy_warmup_samples), saying so in one line: the one the
# init stage became where it is a shipped policy's last stage (skill, location, strike, facing),
# else the one of the stage's own task. About 100M samples in all: ~10 hours on a 2-core CPU. The recipe
# stages run the recipes' current update (256 environments; docs/scale.md, "The learning tax");
# the shipped policies were made with the earlier one (docs/training.md, "The shipped chain").
#
# What made the shipped policies, every stage on the 2-core x86-64 development CPU (cpu preset,
# 2,300-4,200 samples/s): the last stage of each, skill 12.0M samples in 3213 s, location 3.5M in
# 1153 s, strike 2.75M in 832 s, facing 1.5M in 356 s; on the way, location_steer 3.3M in 1226 s,
# location_near 2.5M in 921 s, strike_first 2.0M in 675 s, strike_standing 1.25M in 423 s,
# facing_first 2.5M in 678 s (the trunk's wall times were not kept). The campaign stages below ran
# on the same machine from the committed policies and replaced none of them (docs/results.md, "The
# retraining campaign"): strike_c1 6.06M samples in 2502 s (stopped), location_c1 8.0M in 1773 s,
# facing_c1 4.0M in 1056 s (its 3.0M snapshot passed the rule; not shipped: it walks toward a
# block it is told to face).
# The second round, from the first round's snapshots, on the same machine: facing_c2 2.5M in
# 475 s, location_c2 2.5M in 382 s, strike_c2 2.5M in 629 s, location_c3 1.5M in 349 s and
# strike_c3 1.0M in 679 s (the policy in bfloat16 from strike_c3 on), whose 0.5M snapshot (232 s)
# is the shipped strike policy; the final export takes it from there.
# The third round, on the same machine, replaced none: strike_c4 2.0M in 1275 s, location_c4 1.5M
# in 439 s, skill_c1 stopped at about 6.2M of its 8M (its 1M-5M snapshots measured: none better on
# both coverage AUC and skill top-1); facing_c3 3.0M in 583 s (none of its snapshots better).
# The fourth round, on the same machine: facing_c4 4.0M in 1492 s, facing_c5 1.5M in 468 s,
# facing_c6 1.0M in 298 s and facing_c7 1.5M in 340 s (run as 750k, then resumed to 1.5M), whose
# 1,007,616-sample snapshot (257 s) is the shipped facing policy.
# The fifth round, on the same machine (sharing it with evaluations): facing_c8
# 1.5M in 211 s; strike_c5 stopped at 2.44M (858 s), strike_c6 at 0.93M (470 s), strike_c7 at
# 0.74M (184 s) and strike_l1 at 2.70M (1209 s), each once its snapshots had lost the walk;
# facing_c9 1.5M in 405 s; strike_c8 1.25M in 261 s, whose 253,952-sample snapshot (37 s) is the
# shipped strike policy; strike_c9 0.75M in 135 s (its walk lost from the first snapshot on);
# strike_c10 0.75M in 112 s.
set -euo pipefail
RUNS=${1:-runs/shipped}
shift $(( $# > 0 ? 1 : 0 ))
ONLY=("$@")
PADL=${PADL:-padl}
COMMITTED=${COMMITTED:-padl/data/checkpoints/policies}
WARMUP=500000  # samples the policy waits for a fresh value network and discriminator
mkdir -p "$RUNS"

LOCO='clip_weights={"*": 0.05, walk: 1.0, jog: 1.0, run: 1.0, stealthy_walk: 1.0, zombie_walk: 1.0}'
RUN_W='clip_weights={"*": 0.05, jog: 1.0, run: 1.0, zombie_walk: 0.5, walk: 0.3, stealthy_walk: 0.3}'

task_of() {  # the task a stage's padl-train args name (--recipe or --task)
  while [ $# -gt 1 ]; do
    case $1 in --recipe|--task) echo "$2"; return;; esac
    shift
  done
}

stage() {  # stage NAME INIT SAMPLES padl-train-args...   (INIT: a stage, or - for none)
  local name=$1 init=$2 samples=$3; shift 3
  local out=$RUNS/$name
  if [ ${#ONLY[@]} -gt 0 ] && [[ ! " ${ONLY[*]} " == *" $name "* ]]; then return; fi
  if [ -f "$out/.done" ]; then echo "== $name: done"; return; fi
  if [ -f "$out/model.pt" ]; then
    local have
    have=$( { sed -n 's/^ *"samples": *\([0-9]*\).*/\1/p' "$out/metrics.json" 2>/dev/null || true; } | head -1)
    if [ -n "$have" ] && [ "$have" -ge "$samples" ]; then
      echo "== $name: finished ($have samples)"
    else
      echo "== $name: resuming"
      $PADL train --out "$out" --resume --samples "$samples"
    fi
    touch "$out/.done"
    return
  fi
  local from=()
  if [ "$init" != "-" ]; then
    if [ -f "$RUNS/$init/model.pt" ]; then
      from=(--init "$RUNS/$init")
    else
      local task
      case $init in skill|location|strike|facing) task=$init;; *) task=$(task_of "$@");; esac
      echo "== $name: $RUNS/$init is gone; starting from the committed $task policy ($COMMITTED/$task)"
      from=(--init "$COMMITTED/$task" --set ppo.policy_warmup_samples=$WARMUP)
    fi
  fi
  echo "== $name: training ($samples samples)"
  $PADL train --out "$out" --samples "$samples" "${from[@]}" "$@"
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

# --- the retraining campaign: each task policy trained on from the one above (from the committed
# one where that run is gone); docs/results.md, "The retraining campaign", says which replaced it
stage strike_c1 strike 8000000 --recipe strike --set snapshot_samples=1000000
stage location_c1 location 8000000 --recipe location \
  --set goal.block_angle_deg=180 --set goal.block_angle_curriculum_samples=0 --set snapshot_samples=1000000
# facing from the location policy that runs (the shipped facing descends from a walk-only one)
stage facing_c1 location 4000000 --recipe facing --set snapshot_samples=1000000
# the second round: from the first round's best snapshots (full checkpoints: value network and
# discriminator go on), the tracking weight going on from where it had fallen to
stage facing_c2 facing_c1/snapshots/003006464 2500000 --recipe facing --set snapshot_samples=500000 \
  --set goal.facing_point_prob=0.5
stage location_c2 location_c1/snapshots/007004160 2500000 --recipe location --set snapshot_samples=500000 \
  --set ppo.lr=2e-5 --set clip_weights.run=2.0 --set goal.block_angle_deg=180 --set tracking.weight=0.281 \
  --set tracking.anneal_samples=9000000
stage strike_c2 strike_c1/snapshots/004005888 2500000 --recipe strike --set snapshot_samples=500000 \
  --set clip_weights.walk=2.0 --set tracking.weight=0.186 --set tracking.anneal_samples=6000000
stage location_c3 location_c2/snapshots/001007616 1500000 --recipe location --set snapshot_samples=250000 \
  --set ppo.lr=1e-5 --set clip_weights.run=2.0 --set clip_weights.walk=2.0 --set goal.block_angle_deg=180 \
  --set tracking.weight=0.25 --set tracking.anneal_samples=8000000
stage strike_c3 strike_c2/snapshots/002007040 1000000 --recipe strike --set snapshot_samples=250000 \
  --set ppo.lr=1e-5 --set clip_weights.walk=2.0 --set tracking.weight=0.124 --set tracking.anneal_samples=4000000
# the third round: the shipped strike's jog, from the snapshot it was exported from
stage strike_c4 strike_c3/snapshots/000507904 2000000 --recipe strike --set snapshot_samples=250000 \
  --set ppo.lr=1e-5 --set clip_weights.walk=2.0 --set clip_weights.jog=3.0 --set tracking.weight=0.109 \
  --set tracking.anneal_samples=3500000
# location paid to come within 1 m (its success) instead of 2 m, from location_c2's best snapshot;
# its snapshots act through the mirror on the left as the shipped location policy does
stage location_c4 location_c2/snapshots/001007616 1500000 --recipe location --set snapshot_samples=250000 \
  --set ppo.lr=2e-5 --set clip_weights.run=2.0 --set goal.block_angle_deg=180 --set goal.location_near_m=1.0 \
  --set tracking.weight=0.25 --set tracking.anneal_samples=8000000 --set mirror.side=left
# the skill policy on every clip alike (its reference starts are where it falls), the tracking
# weight going on from where the skill stage left it
stage skill_c1 skill 8000000 --recipe skill --set snapshot_samples=1000000 --set 'clip_weights={"*": 1.0}' \
  --set tracking.weight=0.175 --set tracking.anneal_samples=12000000
# the shipped facing policy with the jog and the run weighted up (it falls under both from standing)
stage facing_c3 facing 3000000 --recipe facing --set "$RUN_W" --set snapshot_samples=500000
# the fourth round: facing_c1 again (snapshots every 500k), then on from its end with the walk
# weighted twice, then at half the learning rate with the walk and the run weighted 1.5; the
# tracking weight restarts at the recipe's in each, and the policy is not held while the fresh value
# network and discriminator of facing_c4 catch up (as it ran)
stage facing_c4 location 4000000 --recipe facing --set snapshot_samples=500000 --set ppo.policy_warmup_samples=0
stage facing_c5 facing_c4 1500000 --recipe facing --set snapshot_samples=250000 --set clip_weights.walk=2.0
stage facing_c6 facing_c5 1000000 --recipe facing --set snapshot_samples=125000 --set ppo.lr=1.0e-5 \
  --set clip_weights.walk=1.5 --set clip_weights.run=1.5
# from facing_c6's snapshot that passed the rule, at a quarter of the recipe's learning rate with
# the run weighted 2
stage facing_c7 facing_c6/snapshots/000630784 1500000 --recipe facing --set snapshot_samples=125000 \
  --set ppo.lr=5.0e-6 --set clip_weights.walk=1.5 --set clip_weights.run=2.0
# the fifth round: facing_c7's shipped snapshot with half its episodes aimed at points 2-5 m away;
# the shipped strike (strike_c3 at 0.5M) with critics of its own (held for 500k samples), then on
# from there at lower learning rates, and without the facing bonus; a strike policy from the
# location policy
stage facing_c8 facing_c7/snapshots/001007616 1500000 --recipe facing --set snapshot_samples=125000 \
  --set ppo.lr=5.0e-6 --set clip_weights.walk=1.5 --set clip_weights.run=2.0 --set goal.facing_point_prob=0.5 \
  --set goal.min_distance=2 --set goal.max_distance=5
STRIKE5=(--recipe strike --set clip_weights.walk=2.0 --set clip_weights.jog=2.0 --set tracking.weight=0.1
  --set tracking.anneal_samples=3500000)
stage strike_c5 strike_c3/snapshots/000507904 3500000 "${STRIKE5[@]}" --set ppo.policy_warmup_samples=500000 \
  --set snapshot_samples=250000 --set ppo.lr=1e-5 --set env.rsi_prob=0.3
stage strike_c6 strike_c5/snapshots/000507904 1250000 "${STRIKE5[@]}" --set snapshot_samples=125000 --set ppo.lr=2e-6
stage strike_c7 strike_c5/snapshots/000507904 1000000 "${STRIKE5[@]}" --set snapshot_samples=125000 --set ppo.lr=5e-6 \
  --set goal.face_block_weight=0
stage strike_l1 location 4000000 --recipe strike --set ppo.policy_warmup_samples=500000 --set snapshot_samples=250000
# strike_c5's 0.5M snapshot (the strike policy shipped before, with critics of its own) with the task
# weight held at its start, 3, instead of adapting down to its floor of 0.5
stage strike_c8 strike_c5/snapshots/000507904 1250000 "${STRIKE5[@]}" --set snapshot_samples=125000 --set ppo.lr=5e-6 \
  --set reward.task_weight_gain=0
# on from strike_c8's shipped snapshot, the weight still held, at a lower learning rate
stage strike_c9 strike_c8/snapshots/000253952 750000 "${STRIKE5[@]}" --set snapshot_samples=65536 --set ppo.lr=2e-6 \
  --set reward.task_weight_gain=0
# strike_c8 with the weight held at 1.5: its 131,072-sample snapshot passes the rule against strike_c8
stage strike_c10 strike_c5/snapshots/000507904 750000 "${STRIKE5[@]}" --set snapshot_samples=125000 --set ppo.lr=5e-6 \
  --set reward.task_weight_gain=0 --set reward.task_weight_init=1.5
# facing_c7's shipped snapshot paid for standing still (turning on the spot)
stage facing_c9 facing_c7/snapshots/001007616 1500000 --recipe facing --set snapshot_samples=125000 \
  --set ppo.lr=5.0e-6 --set clip_weights.walk=1.5 --set clip_weights.run=2.0 --set goal.facing_still_weight=0.5

if [ ${#ONLY[@]} -eq 0 ]; then
  # where each shipped policy comes from: its last stage, or the snapshot of a campaign stage
  declare -A SHIPPED=([skill]=skill [location]=location [strike]=strike_c8/snapshots/000253952 [facing]=facing_c7/snapshots/001007616)
  # the side each acts through the character's mirror on (docs/control.md, "Acting through the mirror")
  declare -A MIRROR=([skill]=off [location]=left [strike]=off [facing]=off)
  for task in skill location strike facing; do
    $PADL export "$RUNS/${SHIPPED[$task]}" --out "$RUNS/policies/$task" --with-critics --mirror "${MIRROR[$task]}" \
      --json  # a later campaign goes on from them
  done
fi
