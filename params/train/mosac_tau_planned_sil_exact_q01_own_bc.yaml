# Experiment (session 10): mosac_tau_planned_sil_exact_q01_own.yaml plus behaviour cloning of the planner's tours at
# the preferences they were planned for (demonstration = β_D = 0.1: −log π(a|s, w_m) on the valid own-preference
# rows, i.e. the rows of missions flown by the planner's tour). Why: at w = (1, 0) the policy misses one device on
# the same held-out placements whatever the seed. On placement 2 000 004 the missed device (3) lies 200 m south of
# p_I, away from p_F: the planner's best tours take it early (2, 4, 3, 0, 1 or 3, 2, …) and collect 100 % for 99.5
# battery; the policy takes 2, 4, 5, 1, 0 and has 48.5 battery left when only device 3 remains, too little to reach it
# and p_F. That early choice is where the critics cannot yet tell the two ways apart, so w·G need not beat V and
# self-imitation is silent; cloning does not wait.
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-planned-sil-exact-q01-own-bc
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
    self_imitation_own_preference: true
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
    demonstration: 0.1
