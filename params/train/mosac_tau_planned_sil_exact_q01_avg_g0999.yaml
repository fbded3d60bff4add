# Experiment (session 13): the shipped config's experiment (mosac_tau_planned_sil_exact_q01_avg.yaml, 500K; run with
# --total-steps 700000 like the shipped policy) with one change: γ = 0.999 instead of 0.995. The paired control of
# mosac_tau_planned_sil_exact_q01_avg_g0999_nobackup.yaml (why: see there): γ = 0.999 with the entropy bonus kept in
# the critics' target, on the config that now learns from the planner's tours (session 6 tried it on sessions 4–9's).
# Judged like it, by best.pt on all 75 placements.
# Result (session 13): stopped at 360K to make room for the 1M extensions, level with the base until then.
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-planned-sil-exact-q01-avg-g0999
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
    self_imitation_critic: 0.1
    self_imitation_source: planned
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
    threads: 1
    precision: bfloat16
    compile_losses: true
    actor_average: 0.0001
