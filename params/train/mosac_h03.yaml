# MOSAC with a constant target entropy H0 = 0.3·H_max and no heated softmax (τ = 1): the paper's plain MOSAC
# (Sec. IV-A). Everything else as params/train/mosac_tau.yaml, so the variants differ only in H and τ.
mosac_trainer:
  ros__parameters:
    name: MOSAC-H03
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 200000
    num_envs: 8
    warmup_steps: 5000
    updates_per_step: 1.0
    batch_size: 128
    buffer_size: 200000
    hidden: [256, 256]
    gamma: 0.995
    critic_lr: 0.0003
    actor_lr: 0.0003
    alpha_lr: 0.0003
    polyak: 0.005
    num_preferences: 3
    initial_alpha: 0.01
    entropy_start: 0.3
    entropy_end: 0.3
    entropy_decay_steps: 100000
    temperature_start: 1.0
    temperature_end: 1.0
    temperature_decay_steps: 40000
    eval_every: 10000
    eval_placements: 5
    checkpoint_every: 10000
    threads: 2
