# (Session 10: "the shipped config" and "mosac_tau.yaml" below mean MOSAC-τ as shipped in sessions 4–9, now
# params/train/previous/mosac_tau_session4.yaml, which is what this experiment changes one thing on.)
# Experiment (session 8): the shipped MOSAC-τ config at one gradient update per environment step (the paper's
# protocol ratio) instead of half: twice the updates on the same data, affordable with the learner's fast path
# (bf16 products, compiled losses), which come along. Why: the data end (w = (1, 0)) misses far devices because
# the critics' values for them are off (acting greedily on the critics: 79.7 %); more updates per sample fit the
# critics closer to their targets.
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-utd1
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 500000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
    warmup_random: 0.2
    updates_per_step: 1.0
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
    entropy_start: 0.6
    entropy_end: 0.3
    entropy_decay_steps: 250000
    temperature_start: 5.0
    temperature_end: 1.5
    temperature_decay_steps: 100000
    eval_every: 20000
    eval_placements: 5
    checkpoint_every: 20000
    threads: 1
    precision: bfloat16
    compile_losses: true
