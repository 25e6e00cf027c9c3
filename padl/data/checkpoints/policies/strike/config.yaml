train:
  task: strike
  num_envs: 256
  samples: 1250000
  seed: 0
  snapshot_samples: 125000
  checkpoint_s: 300.0
  clip_weights:
    '*': 0.05
    walk: 2.0
    jog: 2.0
    run: 1.0
    kick: 0.6
    punch: 0.3
    spinkick: 0.3
    stealthy_walk: 0.3
    zombie_walk: 0.3
  variants:
    mirror: 0.0
    turn: 0.0
  ppo:
    horizon: 32
    epochs: 4
    value_epochs: 0
    minibatches: 16
    lr: 5.0e-06
    clip: 0.2
    gamma: 0.99
    lam: 0.95
    value_coef: 1.0
    grad_clip: 1.0
    update_threads: 0
    fused_adam: true
    policy_warmup_samples: 0
  discriminator:
    lr: 0.0001
    w_d: 0.5
    w_gp: 5.0
    epochs: 1
    gp_fraction: 0.25
  reward:
    task_weight_init: 3.0
    task_weight_gain: 0.0
    alive_bonus: 0.05
  tracking:
    weight: 0.1
    anneal_samples: 3500000
    scale: 0.5
    root_vel_weight: 0.7
    root_vel_scale: 2.0
  network:
    preset: cpu
    hidden_layers: null
    discriminator_hidden: null
    log_std: -2.9
    log_std_lower_body: -3.5
    learn_std: false
    bf16: null
    bf16_policy: null
  env:
    episode_s: 10.0
    rsi_prob: 0.5
    fall_height: 0.3
    fall_on_contact: true
    fall_contact_height: 0.15
    clip_fall_height: true
    clip_fall_margin: 0.1
    action_offset: default_pose
  goal:
    min_distance: 2.0
    max_distance: 8.0
    facing_success_deg: 15.0
    location_success_m: 1.0
    facing_reward_cap: 0.5
    block_angle_deg: 180.0
    block_angle_curriculum_samples: 0
    face_block_weight: 1.0
    location_near_m: 2.0
    direction_block_m: 5.0
    facing_point_prob: 0.0
    facing_still_weight: 0.0
  sim:
    precision: auto
    naconmax: 0
    njmax: 0
  mirror:
    side: 'off'
    above_deg: 30.0
sources:
  init: /work/runs/c48/strike_c5/snapshots/000507904
  dataset: null
  embedding: null
