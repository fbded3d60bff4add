# (Session 10: "the shipped config" and "mosac_tau.yaml" below mean MOSAC-τ as shipped in sessions 4–9, now
# params/train/previous/mosac_tau_session4.yaml, which is what this experiment changes one thing on.)
# Experiment (session 6): the shipped MOSAC-τ config with one change, behaviour_concentration = 0.5: each training
# mission's preference is drawn from Dirichlet(0.5, 0.5) (the arcsine law on w_data) instead of uniformly on the
# simplex. Why: the data end (w = (1, 0)) is what misses its target, and under the uniform D_W only 10 % of the
# missions are flown at w_data > 0.9, so few tours that reach the far devices enter the replay; at 0.5, 20 % are
# (and 20 % at w_energy > 0.9), while 59 % still lie in the middle (0.1 < w_data < 0.9; uniform: 80 %). The J = 3
# preferences of every update stay uniform (D_W, eq. (19)–(24)), so the critics are still fitted for every w.
# Result (session 6): not kept. Best checkpoint (440K) on the 20 held-out placements: HV 0.489, 90.5 % data at
# w = (1, 0), 32.0 battery at w = (0, 1) — inside the spread of the shipped config's two seeds (README).
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-corners
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 500000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
    behaviour_concentration: 0.5
    warmup_random: 0.2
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
