# Experiment (session 13): the shipped config's experiment (mosac_tau_planned_sil_exact_q01_avg.yaml, 500K; run with
# --total-steps 700000 like the shipped policy) with two changes: γ = 0.999 instead of 0.995, and the critics' target
# without the entropy bonus (entropy_backup: false). Why together: at w = (1, 0) the policy loses whole devices it
# never approaches, and with γ = 0.995 a tour that skips a far device is discounted to almost the value of one that
# collects all six (worked example in mosac_tau_gamma0999.yaml: 0.70 against 0.76; at 0.999, 0.80 against 0.94).
# γ = 0.999 alone failed in session 6 on sessions 4–9's config (the energy end came undone), and the likely
# mechanism named then was the soft value's α·H for every slot still to fly, summed over a long horizon; without
# the entropy bonus in the target that sum is gone. Its paired run, γ = 0.999 with the bonus, is
# mosac_tau_planned_sil_exact_q01_avg_g0999.yaml.
# Fixed before any of its results: each seed is judged by its best.pt (the shipped rule) on all 75 placements
# (20 held-out at seeds 2e6+, the quality test's 5 at 3e6+, 50 validation at 1e6+); should this config be shipped,
# the seed is the one whose best.pt collects most at w = (1, 0) on the 50 validation placements.
# Result (session 13): not kept. Seed 3, 700K: best.pt (620K) 0.507 / 95.3 % / 32.0 / 7 of 7 on the 20 held-out
# placements, 90.5 % on validation (the same seed without the changes: 0.531 / 93.8 %, 90.4 %): level at the data end,
# lower in HV.
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-planned-sil-exact-q01-avg-g0999-nobackup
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
