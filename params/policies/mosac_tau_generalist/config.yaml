# precision: float32 (requested auto: this CPU has no bf16 units (no avx512_bf16 or amx_bf16 flag); it would emulate bf16 products)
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
    critic_layer_norm: false     # recorded as true, which the pooled critics ignored: they have no layer norm
    device_order: nearest
    encoder: pooled
    precision: float32
    compile_losses: false
    self_imitation: 0.2
    self_imitation_critic: 0.1
    actor_average: 0.0001
    name: MOSAC-τ generalist (demonstrated, base-weighted)
    scenario: ../scenario.yaml
    family: ../family_base_weighted.yaml
    seed: 0
    total_steps: 1000000
    num_envs: 16
    warmup_steps: 10000
    exploring_starts: 0.0
    guided_missions: 0.25
    guided_planned: 1.0
    self_imitation_source: planned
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
