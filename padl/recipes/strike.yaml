# The strike recipe: knock the block over; walk, jog, run and the attack clips weighted up,
# half the episodes from the standing pose, a reward for facing the block.
# Init: the strike policy before it (scripts/train_shipped.sh, stage strike_rsi50).
#   padl train --recipe strike --init RUNS/strike_rsi50 --out RUNS/strike
# The shipped strike policy (padl/data/checkpoints/policies/strike) is this recipe trained on
# through campaign stages with the settings they name (scripts/train_shipped.sh, strike_c1 to
# strike_c3, strike_c5 and strike_c8, the last with the task weight held at 3,
# `reward.task_weight_gain: 0`; the 253,952-sample snapshot of strike_c8; docs/results.md).
# The update (256 environments, 16 minibatches, the discriminator in 1 of the 4 passes with the
# penalty on a quarter of the real rows, the policy in bfloat16 where the CPU has it, fused Adam)
# is the faster one of docs/scale.md, "The learning tax";
# the shipped policy was trained at 64 environments with every pass for the discriminator.
task: strike
samples: 3000000
num_envs: 256
snapshot_samples: 250000
clip_weights: {"*": 0.05, walk: 1.0, jog: 1.0, run: 1.0, kick: 0.6, punch: 0.3, spinkick: 0.3,
               stealthy_walk: 0.3, zombie_walk: 0.3}
ppo:
  minibatches: 16
  fused_adam: true
  lr: 2.0e-05
discriminator:
  epochs: 1
  gp_fraction: 0.25
network:
  log_std_lower_body: -3.5
  bf16_policy: null
env:
  rsi_prob: 0.5
reward:
  alive_bonus: 0.05
tracking:
  weight: 0.31
  anneal_samples: 10000000
  scale: 0.5
  root_vel_weight: 0.7
goal:
  face_block_weight: 1.0
