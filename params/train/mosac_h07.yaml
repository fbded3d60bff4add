# MOSAC (demonstrated) with a constant target entropy H0 = 0.7·H_max and the plain softmax (τ = 1), paper Sec. III-C /
# Fig. 1. Everything else is the MOSAC-τ (demonstrated) config (params/train/mosac_tau.yaml): the comparison varies H
# and τ only. The paper's MOSAC at this H0 (no demonstrations, no self-imitation) is mosac_h07_paper.yaml.
mosac_trainer:
  ros__parameters:
    name: MOSAC H0=0.7 (demonstrated)
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 1000000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
    guided_planned: 1.0
    self_imitation: 0.2
    self_imitation_critic: 0.1
    self_imitation_source: planned
    updates_per_step: 0.5
    batch_size: 128
    buffer_size: 500000
    hidden: [256, 256]
    critic_layer_norm: true
    device_order: nearest
    gamma: 0.995
    critic_lr: 0.0003
    actor_lr: 0.0003
    alpha_lr: 0.0003
    polyak: 0.005
    num_preferences: 3
    initial_alpha: 0.01
    entropy_start: 0.7
    entropy_end: 0.7
    entropy_decay_steps: 250000
    temperature_start: 1.0
    temperature_end: 1.0
    temperature_decay_steps: 100000
    eval_every: 20000
    eval_placements: 5
    checkpoint_every: 20000
    threads: auto
    precision: auto
    compile_losses: true
    actor_average: 0.0001
