# Experiment (session 12): the shipped config's experiment (mosac_tau_planned_sil_exact_q01_avg.yaml, 500K; run with
# --total-steps 700000 like the shipped policy) with one change: the critics' target without the entropy bonus
# (entropy_backup: false; α log π stays in the actor's loss). On the 50 validation placements the shipped policy
# collects more data at w = (0.9, 0.1) than at w = (1, 0) (90.7 % against 89.5 %; seed 3's best.pt 91.0 % against
# 90.4 %): at w = (1, 0) nothing charges for slots spent hovering and wandering, and a soft value pays α·H for each
# of them. Without the bonus the critics value the returns alone, and self-imitation compares a demonstration's
# return with a value of the same kind.
# Fixed before seed 4's run had finished (seed 3's held-out figures known): each seed is judged by its best.pt (the
# shipped rule); should this config be shipped, the seed is the one whose best.pt collects most at w = (1, 0) on the
# 50 validation placements (seeds 1e6+), not the one that does best on the held-out placements.
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-planned-sil-exact-q01-avg-nobackup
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
    gamma: 0.995
    entropy_backup: false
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
