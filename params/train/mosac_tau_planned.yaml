# (Session 10: "the shipped config" and "mosac_tau.yaml" below mean MOSAC-τ as shipped in sessions 4–9, now
# params/train/previous/mosac_tau_session4.yaml, which is what this experiment changes one thing on.)
# Experiment (session 7): the shipped MOSAC-τ config with one change, guided_planned = 1: the guided missions (a
# quarter of the training missions) fly the full-knowledge planner's tour for the mission's own preference
# (uav_morl/references/tour.py best_tour: the 24 best tours by a mean-channel model flown from the mission's
# state, the best flown one kept; ≈ 0.1 s a mission) instead of the Naive rule's N nearest devices. Why: the data
# end (w = (1, 0)) misses its target because the critic never sees tours that reach the far devices in a good
# order — a nearest-first rule does not fly them and a heated-up policy rarely does. Flown by the trainer's tour
# rule without its 20 % random actions, these tours collect 97.0 % at w = (1, 0) on the 20 held-out placements
# (the planner: 97.3 %, Naive's full tour 91.7 %). The critic still evaluates π (eq. 20). threads: 1, so that two
# seeds run side by side on the 2 cores.
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau-planned
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 500000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
    guided_planned: 1.0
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
