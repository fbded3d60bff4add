# (Session 10: "the shipped config" and "mosac_tau.yaml" below mean MOSAC-τ as shipped in sessions 4–9, now
# params/train/previous/mosac_tau_session4.yaml, which is what this experiment changes one thing on.)
# Experiment (session 5): the shipped MOSAC-τ config with one change, γ = 0.999 instead of 0.995. Why: the
# evaluation is undiscounted, and at w = (1, 0) the shipped policy misses whole devices far from its route. With
# γ = 0.995 over a ~100-slot mission, a tour that empties the near devices early and never reaches the far one is
# discounted to almost the value of one that collects all six (≈ 0.70 vs 0.76 of the data in a worked example:
# the far device first delays the others), so small critic errors pick the wrong one; at 0.999 the gap is 0.80 vs
# 0.94. Episodes end within 200 slots and the normalised returns lie in [−1, 1], so the critics stay bounded.
# Result (session 6): not kept. Seed 0 stopped at 380K (the energy end came undone: battery 99.8 at w = (0, 1) at
# 340K); best checkpoint on the 20 held-out placements HV 0.435, 85.4 % data at w = (1, 0), 36.6 battery at
# w = (0, 1) — the shipped config: 0.518, 91.1 %, 32.0 (README, "Tried and not kept").
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-gamma0999
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 500000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
    warmup_random: 0.2
    updates_per_step: 0.5
    batch_size: 128
    buffer_size: 500000
    hidden: [256, 256]
    critic_layer_norm: true
    device_order: nearest
    gamma: 0.999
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
    threads: 2
