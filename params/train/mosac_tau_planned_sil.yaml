# Experiment (session 8): the planned-guidance config (mosac_tau_planned.yaml) with self-imitation of the planner's
# tours only (self_imitation_source: planned). Why: with planned guided missions alone the critic sees the
# planner's tours but the actor learns them only through the critic's estimate, and at the data end that estimate
# is what misses the far device (acting greedily on the critics collects 79.7 % at w = (1, 0), README). Self-
# imitation (Oh et al. 2018; mosac.py self_imitation_losses) makes the actor imitate a planned mission's action
# at w where the mission's return w·G beats the critics' soft value, and bounds the critics below by w·G; from
# planned missions only, unlike session 4's try, which imitated every arrived mission, heated-up behaviour
# included (95 % of the rows counted as better; stopped at 80K). β_π = 0.2 (the actor term is then of the order of
# eq. (22)'s loss), β_Q = 0.01 as in session 4. With the learner's fast path (bf16 products, compiled losses).
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-planned-sil
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 500000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
    guided_planned: 1.0
    self_imitation: 0.2
    self_imitation_critic: 0.01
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
