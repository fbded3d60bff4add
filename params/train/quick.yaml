mosac_trainer:
  ros__parameters:
    name: quick
    scenario: ../scenario.yaml
    total_steps: 40000
    num_envs: 16
    warmup_steps: 2000
    updates_per_step: 0.25
    batch_size: 128
    buffer_size: 100000
    entropy_start: 0.6
    entropy_end: 0.3
    entropy_decay_steps: 40000
    temperature_start: 5.0
    temperature_end: 1.5
    temperature_decay_steps: 20000
    eval_every: 5000
    eval_placements: 5
    checkpoint_every: 20000
