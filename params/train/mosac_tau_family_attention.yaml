# The generalist with MOSAC-ATT's kind of set encoder (arXiv 2601.14092): device tokens and a UAV-and-preference
# token, self-attention without positional encoding, max-pooling over the devices (uav_morl/learn/set_encoder.py,
# width 64, 2 attention layers, a 2 × 256 head). It is mosac_tau_family.yaml (the shipped generalist's config: its
# header says what each choice is) with two differences:
#   name: MOSAC-τ generalist, attention (demonstrated), encoder: set — attention instead of the deep set
# An update costs about 4× the deep set's: 4.1 updates/s against 16.4 (batch 128 × J = 3, one thread, Intel Xeon
# @ 2.60GHz without bf16 units, a training on the other core; docs/experiments.md, 2026-12-17), so its 1M steps
# (500 000 updates) take about a day and a half there. No policy of it has been trained to completion; the shipped
# generalist uses the deep set.
mosac_trainer:
  ros__parameters:
    name: MOSAC-τ generalist, attention (demonstrated)
    scenario: ../scenario.yaml
    family: ../family.yaml
    seed: 0
    total_steps: 1000000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.0
    guided_missions: 0.25
    guided_planned: 1.0
    self_imitation: 0.2
    self_imitation_critic: 0.1
    self_imitation_source: planned
    updates_per_step: 0.5
    batch_size: 128
    buffer_size: 500000
    hidden: [256, 256]
    critic_layer_norm: false
    device_order: nearest
    encoder: set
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
    threads: auto
    precision: auto
    compile_losses: false
    actor_average: 0.0001
