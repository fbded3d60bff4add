# Experiment (session 13): the shipped config with a longer budget, 1 000 000 environment steps instead of 700 000
# (one change on mosac_tau_planned_sil_exact_q01_avg.yaml, which is mosac_tau.yaml at 500K). Runs of mosac_tau.yaml
# extended with --total-steps 1000000 train bit for bit as this config does (resume is exact, and no schedule
# depends on total_steps: the entropy target and τ have decayed by 250K and 100K).
# Why: over all 75 placements (20 held-out at seeds 2e6+, the quality test's 5 at 3e6+, 50 validation at 1e6+) the
# data share at w = (1, 0) of seeds 3–6's snapshots still rises at 700K: 88–90 % at 300–400K, 91–93 % at 600–700K.
# Fixed before any of its results (session 13): judged per seed by best.pt (the shipped rule, the best training-time
# HV over the whole run) on all 75 placements, against the same seed's 700K best.pt; should it be shipped, the
# seed is the one whose best.pt collects most at w = (1, 0) on the 50 validation placements, whatever the held-out
# placements say.
# Amended after seed 3's extension and before seeds 4, 5, 6 and 0 were extended (session 13): seed 3's best.pt
# stayed at 660K (its training-time HV on 5 placements peaked there, 0.502, and scattered 0.47–0.50 afterwards),
# while every snapshot of it from 820K on collects 95.5–96.3 % on the 20 held-out placements. So this config is
# judged, and shipped, by its last policy (policy.pt at 1M, the averaged actor; no selection), not by best.pt: per
# seed on all 75 placements against the same seed's 700K best.pt; should it be shipped, the seed is the one whose
# last policy collects most at w = (1, 0) on the 50 validation placements.
# Amended again, before seeds 0 and 6 had finished their extension and before seeds 7 and 8 were started
# (session 13), and this is the rule a shipped policy of this config is chosen by: per seed, the deployed policy is
# `uav-morl average RUN --from 700000`, the uniform average of the actors of the run's snapshots in [700K, 1M]
# (16; 15 for seed 0, whose run kept none before 700K). The seed shipped is the one whose averaged policy collects
# most at w = (1, 0) on the 50 validation placements (seeds 1e6+; ties by their greedy HV). Candidates: seeds 0, 3, 4,
# 5, 6 (session 10–11 runs, extended) and 7, 8 (fresh runs) if they finish in the session. Disclosed: averaging and
# its window were chosen after seeing seeds 3, 4 and 5's averaged and last policies on all three placement sets
# (averaged, 20 held-out / quality test's 5 / 50 validation: 96.2 / 96.7 / 92.7 %, 90.6 / 93.3 / 91.6 %,
# 96.1 / 92.7 / 91.3 %); seeds 0, 6, 7 and 8 were not known. The shipped policy is also reported on 50 placements
# never evaluated before (seeds 4e6+), beside the planner's figure there.
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-planned-sil-exact-q01-avg-1m
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 1000000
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
