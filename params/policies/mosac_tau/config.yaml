# MOSAC-τ, the shipped policy's config (paper Sec. III-D). The paper's settings are kept where it gives them
# (H0 = 0.6·H_max → H_final = 0.3·H_max, τ0 = 5 → τ_final = 1.5, 2 × 256 MLPs, J = 3, one update per
# environment step); its 500K-step budget is cut to what a 2-core session trains in about an hour, and the
# schedules are cut in proportion (μ_τ = 100K of 500K in the paper → 20 % of the budget). Parameters the paper
# leaves open are chosen here and explained in README.md ("Parameters the paper left open").
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau
    scenario: ../../scenario.yaml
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
    entropy_start: 0.6
    entropy_end: 0.3
    entropy_decay_steps: 100000
    temperature_start: 5.0
    temperature_end: 1.5
    temperature_decay_steps: 40000
    eval_every: 10000
    eval_placements: 5
    checkpoint_every: 10000
    threads: 2
