# The shipped location policy (padl/data/checkpoints/policies/location): go to the block,
# blocks ahead first (within 20 degrees of the start heading, widening to any direction over
# 3M samples), a reward for facing the block, locomotion clips weighted up.
# Init: the skill policy that walks, jogs and runs (scripts/train_shipped.sh, stage skill_run).
#   padl train --recipe location --init RUNS/skill_run --out RUNS/location
# The update (256 environments, 16 minibatches, the discriminator in 1 of the 4 passes with the
# penalty on a quarter of the real rows, the policy in bfloat16 where the CPU has it, fused Adam)
# is the faster one of docs/scale.md, "The learning tax";
# the shipped policy was trained at 64 environments with every pass for the discriminator.
task: location
samples: 3500000
num_envs: 256
clip_weights: {"*": 0.05, walk: 1.0, jog: 1.0, run: 1.0, stealthy_walk: 1.0, zombie_walk: 1.0}
ppo:
  minibatches: 16
  fused_adam: true
  lr: 5.0e-05
discriminator:
  epochs: 1
  gp_fraction: 0.25
network:
  log_std_lower_body: -3.5
  bf16_policy: null
reward:
  alive_bonus: 0.05
tracking:
  weight: 0.5
  anneal_samples: 16000000
  scale: 0.5
  root_vel_weight: 0.7
goal:
  face_block_weight: 1.0
  block_angle_deg: 20.0
  block_angle_curriculum_samples: 3000000
