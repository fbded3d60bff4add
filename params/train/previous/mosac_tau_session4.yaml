# MOSAC-τ as it was shipped from session 4 to session 9 (params/train/mosac_tau.yaml until session 10; its policy
# and evaluation are in git history, e.g. `git show 7cf52b2:params/policies/mosac_tau/evaluation.json`). Kept as
# the base the experiments of sessions 3–9 (params/train/mosac_tau_*.yaml) each change one thing on, and what
# test_shipped_configs_follow_the_paper checks them against. The paper's settings where it gives them; the rest as
# the README's "Parameters the paper left open" explains.
mosac_trainer:
  ros__parameters:
    name: MOSAC-tau
    scenario: ../../scenario.yaml
    seed: 0
    total_steps: 500000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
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
    threads: 2
