# The shipped facing policy (padl/data/checkpoints/policies/facing): face a direction, the
# reward paid all the way to it, half the episodes from the standing pose, locomotion clips
# weighted up.
# Init: the facing policy before it (scripts/train_shipped.sh, stage facing_loc).
#   padl train --recipe facing --init RUNS/facing_loc --out RUNS/facing
# The update (256 environments, 16 minibatches, the discriminator in 1 of the 4 passes with the
# penalty on a quarter of the real rows, the policy in bfloat16 where the CPU has it, fused Adam)
# is the faster one of docs/scale.md, "The learning tax";
# the shipped policy was trained at 64 environments with every pass for the discriminator.
task: facing
samples: 1500000
num_envs: 256
snapshot_samples: 250000
clip_weights: {"*": 0.05, walk: 1.0, jog: 1.0, run: 1.0, stealthy_walk: 1.0, zombie_walk: 1.0}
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
  weight: 0.42
  anneal_samples: 13500000
  scale: 0.5
  root_vel_weight: 0.7
goal:
  facing_reward_cap: 1.0
