# The offline-versus-online comparison (README, "Bags and Rerun"): the MOSAC-τ config at a 60 000-step budget
# (30 000 updates), schedules scaled with it. Online: `uav-morl train --config params/experiments/compare_60k.yaml`;
# offline: the same with `--from-bags` over bags collected by an exploring policy.
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-60K
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 60000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
    warmup_random: 0.2
    updates_per_step: 0.5
    batch_size: 128
    buffer_size: 100000
    hidden: [256, 256]
    critic_layer_norm: true
    gamma: 0.995
    critic_lr: 0.0003
    actor_lr: 0.0003
    alpha_lr: 0.0003
    polyak: 0.005
    num_preferences: 3
    initial_alpha: 0.01
    entropy_start: 0.6
    entropy_end: 0.3
    entropy_decay_steps: 30000
    temperature_start: 5.0
    temperature_end: 1.5
    temperature_decay_steps: 12000
    eval_every: 20000
    eval_placements: 5
    checkpoint_every: 20000
    threads: 2
