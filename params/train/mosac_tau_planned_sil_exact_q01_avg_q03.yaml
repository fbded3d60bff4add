# Experiment (session 11): the shipped config's experiment (mosac_tau_planned_sil_exact_q01_avg.yaml, 500K) with
# the planned missions' returns-to-go bounding the critics from below at three times the weight (self_imitation_critic
# = β_Q: 0.1 → 0.3). In session 9, β_Q 0.01 → 0.1 on the tours flown as planned took the data end at w = (1, 0) from
# 91.7 % to 93.7 % (seed 0, 20 held-out placements); the question is whether the trend goes on. Run with --snapshots
# and judged like the shipped config's seeds by `uav-morl select` (same seeds, so paired with them).
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-planned-sil-exact-q01-avg-q03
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
    self_imitation_critic: 0.3
    self_imitation_source: planned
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
    actor_average: 0.0001
