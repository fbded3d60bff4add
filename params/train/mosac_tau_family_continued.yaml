# The shipped generalist continued from its own actor (start_from), with the base-weighted family: its critics,
# alpha and replay start afresh (the policy checkpoint carries only the actor), so the loaded actor flies the warm-up
# and holds while the critics learn its values for 5 000 updates. alpha starts where the shipped run ended (0.00109
# at 780K), and the entropy target and temperature stay at the values the shipped run had reached (0.3, 1.5).
mosac_trainer:
  ros__parameters:
    name: MOSAC-τ generalist (demonstrated, base-weighted, continued)
    scenario: ../scenario.yaml
    family: ../family_base_weighted.yaml
    seed: 0
    total_steps: 160000
    num_envs: 16
    warmup_steps: 10000
    start_from: ../policies/mosac_tau_generalist/policy.pt
    critic_warmup_updates: 5000
    exploring_starts: 0.0
    guided_missions: 0.25
    guided_planned: 1.0
    self_imitation: 0.2
    self_imitation_critic: 0.1
    self_imitation_source: planned
    updates_per_step: 0.5
    batch_size: 128
    buffer_size: 500000
    hidden: [256, 256]
    critic_layer_norm: false
    device_order: nearest
    encoder: pooled
    gamma: 0.995
    critic_lr: 0.0003
    actor_lr: 0.0003
    alpha_lr: 0.0003
    polyak: 0.005
    num_preferences: 3
    initial_alpha: 0.00109
    entropy_start: 0.3
    entropy_end: 0.3
    entropy_decay_steps: 250000
    temperature_start: 1.5
    temperature_end: 1.5
    temperature_decay_steps: 100000
    eval_every: 20000
    eval_placements: 5
    checkpoint_every: 20000
    threads: auto
    precision: auto
    compile_losses: false
    actor_average: 0.0001
