train:
  task: location
  num_envs: 64
  samples: 3500000
  seed: 0
  snapshot_samples: 0
  clip_weights:
    '*': 0.05
    walk: 1.0
    jog: 1.0
    run: 1.0
    stealthy_walk: 1.0
    zombie_walk: 1.0
  ppo:
    horizon: 32
    epochs: 4
    minibatches: 4
    lr: 5.0e-05
    clip: 0.2
    gamma: 0.99
    lam: 0.95
    value_coef: 1.0
    grad_clip: 1.0
    update_threads: 0
  discriminator:
    lr: 0.0001
    w_d: 0.5
    w_gp: 5.0
  reward:
    task_weight_init: 3.0
    task_weight_gain: 0.5
    alive_bonus: 0.05
  tracking:
    weight: 0.5
    anneal_samples: 16000000
    scale: 0.5
    root_vel_weight: 0.7
    root_vel_scale: 2.0
  network:
    preset: cpu
    discriminator_hidden:
    - 256
    - 256
    log_std: -2.9
    log_std_lower_body: -3.5
    learn_std: false
    hidden_layers: null
    bf16: null
  env:
    episode_s: 10.0
    rsi_prob: 0.9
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
    block_angle_deg: 20.0
    block_angle_curriculum_samples: 3000000
    face_block_weight: 1.0
    location_near_m: 2.0
    direction_block_m: 5.0
  mirror:
    side: left
    above_deg: 30.0
