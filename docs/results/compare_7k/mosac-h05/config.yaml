mosac_trainer:
  ros__parameters:
    hidden:
    - 256
    - 256
    gamma: 0.995
    critic_lr: 0.0003
    actor_lr: 0.0003
    alpha_lr: 0.0003
    polyak: 0.005
    num_preferences: 3
    initial_alpha: 0.01
    critic_layer_norm: true
    name: MOSAC-H05
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 7000
    num_envs: 16
    warmup_steps: 140
    warmup_policy: uniform
    warmup_random: 0.2
    exploring_starts: 0.5
    guided_missions: 0.25
    n_step: 1
    updates_per_step: 0.5
    batch_size: 128
    buffer_size: 7000
    entropy_start: 0.5
    entropy_end: 0.5
    entropy_decay_steps: 3500
    temperature_start: 1.0
    temperature_end: 1.0
    temperature_decay_steps: 1400
    eval_every: 3500
    eval_placements: 3
    checkpoint_every: 7000
    threads: 2
