# Experiment (session 13): the shipped config's experiment (mosac_tau_planned_sil_exact_q01_avg.yaml, 500K; run with
# --total-steps 700000 like the shipped policy) with one change: half the planner's missions are flown, and planned,
# for a preference at the data end (planned_data_end: 0.5, w_data drawn uniformly in [0.9, 1]). Why: the data end is
# where the policy falls short of the planner (it misses whole devices at w = (1, 0) that the planner's tours
# collect), and with D_W only one planned mission in ten is flown there: 2.5 % of all missions. With the change,
# 0.25 × (0.5 + 0.5 × 0.1) ≈ 14 % of the missions are the planner's tours at the data end, which self-imitation
# learns from (the actor where w·G beats the critics' value, the critics as a lower bound).
# Fixed before any of its results: each seed is judged by its best.pt (the shipped rule) on all 75 placements
# (20 held-out at seeds 2e6+, the quality test's 5 at 3e6+, 50 validation at 1e6+); should this config be shipped,
# the seed is the one whose best.pt collects most at w = (1, 0) on the 50 validation placements.
# Result (session 13): not kept. Seed 3, 700K: best.pt (380K) 0.485 / 92.2 % / 32.0 / 7 of 7 on the 20 held-out
# placements, 88.3 % on validation; the last policy 0.522 / 95.1 %, 90.5 % on validation; over all 75 placements its
# snapshots were level with or behind the same seed without the change (README, "Tried and not kept").
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-planned-sil-exact-q01-avg-dataend
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 500000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
    guided_planned: 1.0
    guided_planned_random: 0.0
    planned_data_end: 0.5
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
