# The config as run by `uav-morl train --config params/train/mosac_tau.yaml --out runs/tau_s6 --seed 6 --threads 1
# --snapshots` (the shipped config itself, seed 6, all 700 000 steps in one go, 44.2 min beside another run; session 11);
# policy.pt is its best.pt (step 700 000). Scenario path rewritten relative to this folder.
mosac_trainer:
  ros__parameters:
    hidden:
    - 256
    - 256
    gamma: 0.995
    critic_lr: 0.0003
    actor_lr: 0.0003
    alpha_lr: 0.0003
    polyak: 0.005
    num_preferences: 3
    initial_alpha: 0.01
    critic_layer_norm: true
    device_order: nearest
    precision: bfloat16
    compile_losses: true
    self_imitation: 0.2
    self_imitation_critic: 0.1
    self_imitation_own_preference: false
    demonstration: 0.0
    actor_average: 0.0001
    name: MOSAC-tau
    scenario: ../../../../scenario.yaml
    seed: 6
    total_steps: 700000
    num_envs: 16
    warmup_steps: 10000
    warmup_policy: uniform
    warmup_random: 0.2
    exploring_starts: 0.5
    guided_missions: 0.25
    guided_random_order: 0.0
    guided_planned: 1.0
    guided_planned_random: 0.0
    self_imitation_source: planned
    behaviour_concentration: 1.0
    n_step: 1
    updates_per_step: 0.5
    batch_size: 128
    buffer_size: 500000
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
