# (Session 10: "the shipped config" and "mosac_tau.yaml" below mean MOSAC-τ as shipped in sessions 4–9, now
# params/train/previous/mosac_tau_session4.yaml, which is what this experiment changes one thing on.)
# MOSAC-τ with 3-step critic targets (n_step: 3, not in the paper; see uav_morl/learn/replay.py): otherwise
# the config of params/train/mosac_tau.yaml as it was when this ran
# (device_order: fixed; the shipped config now reads the devices nearest first), whose comment follows.
# (Paper Sec. III-D.) The paper's settings are kept where it gives them
# (H0 = 0.6·H_max → H_final = 0.3·H_max, τ0 = 5 → τ_final = 1.5 over μ_τ = 100K steps, 2 × 256 MLPs, J = 3,
# 500K environment steps). Parameters the paper leaves open are chosen here and explained in README.md
# ("Parameters the paper left open"): among them, half an update per environment step over 16 parallel
# scenarios (twice the placements per update of the paper's protocol, for the same compute) and layer-normalised
# critics (the plain ones diverged after ~60K updates in every run of session 1), exploring starts (half the
# training missions begin from a random feasible state; evaluation: p_I only) and guided missions (a quarter are
# flown by the Naive family with 20 % random actions: missions that reach p_F with battery to spare, which a
# high-entropy policy almost never flies — without them the critic cannot see that flying home saves energy).
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 500000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
    warmup_random: 0.2
    n_step: 3
    updates_per_step: 0.5
    batch_size: 128
    buffer_size: 500000
    hidden: [256, 256]
    critic_layer_norm: true
    device_order: fixed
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
    threads: 2
