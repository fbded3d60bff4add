# MOSAC-τ over the scenario family (params/family.yaml: K 1–16, batteries 70–150, three starts and three
# destinations, nine cities): the generalist. The shipped generalist (params/policies/mosac_tau_generalist/) is this
# config at seed 0 to 580 000 steps, continued with mosac_tau_family_base.yaml, chosen among candidates of several
# runs on validation scenarios (docs/generalist.md). It is the shipped specialist's config (mosac_tau.yaml: its
# header says what each choice is) with five differences:
# - each mission's scenario is drawn from the family (family);
# - the actor and the critics read the devices through a set function (encoder: pooled, a deep set: each device's
#   block with the UAV's numbers and w, max- and mean-pooled over the devices, so any K and any numbering);
# - critics without layer normalisation (critic_layer_norm: false): the set functions' critics have none;
# - no exploring starts: each mission starts at its own scenario's p_I;
# - eager losses: with the pooled set function torch.compile made the updates slower (10.9 against 15.4 updates/s
#   on one thread of an Intel Xeon @ 2.60GHz without bf16 units, 2026-12-17).
# A quarter of the missions are flown by the full-knowledge planner's tour in the mission's own scenario
# (uav_morl/references/demonstrator.py FamilyTours; past K = 7 the tours are ranked by Held-Karp over subsets).
mosac_trainer:
  ros__parameters:
    name: MOSAC-τ generalist (demonstrated)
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
    encoder: pooled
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
