# The config as run by `uav-morl train --config params/train/mosac_tau_planned_sil_exact_q01_avg.yaml --out
# runs/avg_s0` (seed 0; that file's parameters, all of them, are now params/train/mosac_tau.yaml's, with
# total_steps 700000), trained to 500 000 steps and resumed with `--total-steps 700000` (48.6 min in all);
# policy.pt is its best.pt (step 580 000, the best greedy hypervolume of the training-time evaluations), holding
# the averaged actor (`actor` — what ships) and the online one (`online_actor`, for diagnosis). Scenario path
# rewritten relative to this folder.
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
    actor_average: 0.0001
    name: MOSAC-tau-planned-sil-exact-q01-avg
    scenario: ../../scenario.yaml
    seed: 0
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
