# MOSAC-τ, the shipped policy's config (paper Sec. III-D). The shipped policy (params/policies/mosac_tau/) is this
# config trained at seed 3 for 1 000 000 steps with --snapshots, then `uav-morl average RUN --from 700000`: the
# uniform average of the run's snapshots in [700K, 1M]. Seed 3 is the seed whose average collects most at w = (1, 0)
# on the 50 validation placements (docs/results/selection_1m/). The paper's settings are kept where it gives them (H0
# = 0.6·H_max → H_final = 0.3·H_max, τ0 = 5 → τ_final = 1.5 over μ_τ = 100K steps, 2 × 256 MLPs, J = 3). Parameters
# the paper leaves open are chosen here and explained in README.md ("Parameters the paper left open"): half an update
# per environment step over 16 parallel scenarios, layer-normalised critics, exploring starts (half the training
# missions begin from a random feasible state; evaluation: p_I only), networks that read the devices nearest first
# (device_order: nearest), 1M steps, and what MOSAC learns from besides its own missions: a quarter of the training
# missions are flown by the full-knowledge planner's tour for the mission's own preference, as planned
# (guided_missions, guided_planned), and self-imitation learns from those demonstrations only
# (β_π = 0.2, β_Q = 0.1, self_imitation_source: planned); hence its name, "MOSAC-τ (demonstrated)", apart from the
# paper's MOSAC-τ (params/train/mosac_tau_paper.yaml: no demonstrations, no self-imitation, none of the choices above
# that the paper does not make). What is evaluated, selected and shipped is a Polyak average of the actor's weights
# (actor_average 1e-4). Compiled losses; precision and threads auto (uav_morl/learn/arithmetic.py: bf16 products only
# on a CPU with bf16 units where a probe shows them faster, the cores the process may use; two runs side by side:
# --threads 1 each). The shipped policy was trained with bf16 products on one thread, on a CPU with AMX (its
# config.yaml records it); --precision bfloat16 --threads 1 repeats that arithmetic.
mosac_trainer:
  ros__parameters:
    name: MOSAC-τ (demonstrated)
    scenario: ../scenario.yaml
    seed: 0
    total_steps: 1000000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.5
    guided_missions: 0.25
    guided_planned: 1.0
    self_imitation: 0.2
    self_imitation_critic: 0.1
    self_imitation_source: planned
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
    threads: auto
    precision: auto
    compile_losses: true
    actor_average: 0.0001
