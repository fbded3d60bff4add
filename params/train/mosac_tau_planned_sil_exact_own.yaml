# Experiment (session 9): mosac_tau_planned_sil_exact.yaml (the planner's tours flown as planned) with
# self-imitation also at each row's own mission preference (self_imitation_own_preference: true). Why: a tour is
# planned for its mission's preference w_m; at the J uniformly sampled preferences it beats the critics' value
# only by chance, and near w = (1, 0), the end that falls short, uniform draws seldom land. Everything else as
# mosac_tau_planned_sil_exact.yaml.
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-planned-sil-exact-own
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 500000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
    guided_planned: 1.0
    guided_planned_random: 0.0
    self_imitation: 0.2
    self_imitation_critic: 0.01
    self_imitation_source: planned
    self_imitation_own_preference: true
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
    threads: 1
    precision: bfloat16
    compile_losses: true
