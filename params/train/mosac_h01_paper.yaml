# MOSAC as the paper describes it, with a constant target entropy H0 = 0.1·H_max and the plain softmax (τ = 1),
# paper Sec. III-C / Fig. 1. Everything else is the paper's MOSAC-τ config (params/train/mosac_tau_paper.yaml, whose
# header gives each choice): the comparison varies H and τ only. The demonstrated variant is mosac_h01.yaml.
mosac_trainer:
  ros__parameters:
    name: MOSAC H0=0.1
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 500000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.0
    guided_missions: 0.0
    guided_planned: 0.0
    self_imitation: 0.0
    self_imitation_critic: 0.0
    self_imitation_source: all
    updates_per_step: 0.5
    batch_size: 128
    buffer_size: 500000
    hidden: [256, 256]
    critic_layer_norm: false
    device_order: fixed
    gamma: 0.995
    critic_lr: 0.0003
    actor_lr: 0.0003
    alpha_lr: 0.0003
    polyak: 0.005
    num_preferences: 3
    initial_alpha: 0.01
    entropy_start: 0.1
    entropy_end: 0.1
    entropy_decay_steps: 250000
    temperature_start: 1.0
    temperature_end: 1.0
    temperature_decay_steps: 100000
    eval_every: 10000
    eval_placements: 5
    checkpoint_every: 20000
    threads: auto
    precision: auto
    compile_losses: true
    actor_average: 0.0
