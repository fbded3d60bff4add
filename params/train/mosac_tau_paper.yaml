# MOSAC-τ as the paper describes it (Sec. III-C/D, Alg. 1, Sec. IV): the algorithm alone, learning from its own
# missions only. The demonstrated variant that ships is params/train/mosac_tau.yaml ("MOSAC-τ (demonstrated)"); this
# file differs from it in the keys below and nothing else (test/test_paper_configs.py checks it).
#
# The paper's settings: H0 = 0.6·H_max → H_final = 0.3·H_max, τ0 = 5 → τ_final = 1.5 over μ_τ = 100K steps, J = 3
# preferences per transition, 2 × 256 MLPs, 500K steps, an evaluation every 10K steps. Where this file differs from
# mosac_tau.yaml, and why:
#   name: MOSAC-τ — the paper's name; the shipped variant is "MOSAC-τ (demonstrated)" in every table and figure.
#   total_steps: 500000, eval_every: 10000 — the paper's budget and evaluation cadence (the demonstrated variant
#     trains 1M steps and evaluates every 20K).
#   guided_missions: 0, guided_planned: 0 — no planner demonstrations: Alg. 1 step 8 samples every action from π^τ.
#   self_imitation: 0, self_imitation_critic: 0, self_imitation_source: all — no self-imitation: the losses are
#     eqs. (19), (22) and (24) only (the source is moot at weight 0; `all` is the default, `planned` would name
#     missions that are not flown).
#   exploring_starts: 0 — every mission starts at p_I with full buffers and battery, as the MOMDP's μ does; the paper
#     describes no other start.
#   critic_layer_norm: false — plain 2 × 256 critics: the paper gives the networks as fully connected 2 × 256 and
#     nothing more, and the plainest reading of that is no normalisation layer.
#   device_order: fixed — the networks read the state as the paper writes it (eq. 11: the devices in their order),
#     not sorted nearest first.
#   actor_average: 0 — what is evaluated is the actor that learns, not a Polyak average of it.
# What the paper leaves open is kept as in mosac_tau.yaml (README.md, "Parameters the paper left open"): γ = 0.995
# (every mission ends within the step cap), learning rates 3e-4 for the critics, the actor and α, α0 = 0.01,
# batch 128 transitions (× J = 3 preferences), a 500K-transition buffer, Polyak rate 0.005, 10K warm-up steps of
# uniformly random valid actions, half an update per environment step, the target entropy's decay over 250K steps
# (the paper decays it but gives no duration), 16 scenarios collected in parallel (Alg. 1 flies one mission after
# another; in parallel the same kind of transitions arrive in another order), 5 placements per evaluation. The
# arithmetic is not the algorithm's: compiled losses, precision and threads auto (uav_morl/learn/arithmetic.py).
mosac_trainer:
  ros__parameters:
    name: MOSAC-τ
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 500000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.0
    guided_missions: 0.0
    guided_planned: 0.0
    self_imitation: 0.0
    self_imitation_critic: 0.0
    self_imitation_source: all
    updates_per_step: 0.5
    batch_size: 128
    buffer_size: 500000
    hidden: [256, 256]
    critic_layer_norm: false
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
    eval_every: 10000
    eval_placements: 5
    checkpoint_every: 20000
    threads: auto
    precision: auto
    compile_losses: true
    actor_average: 0.0
