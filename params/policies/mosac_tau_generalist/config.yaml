# precision: bfloat16 (requested auto: avx512_bf16; probe: float32 30.9 ms, bf16 20.9 ms per pass)
mosac_trainer:
  ros__parameters:
    hidden:
    - 256
    - 256
    gamma: 0.995
    critic_lr: 0.0003
    actor_lr: 0.0001
    alpha_lr: 0.0003
    polyak: 0.005
    num_preferences: 3
    initial_alpha: 0.00109
    critic_layer_norm: false
    device_order: nearest
    encoder: pooled
    precision: bfloat16
    compile_losses: false
    self_imitation: 0.2
    self_imitation_critic: 0.1
    actor_average: 0.0001
    name: MOSAC-τ generalist (demonstrated, base-weighted, continued gently)
    scenario: ../scenario.yaml
    family: ../family_base_weighted.yaml
    seed: 0
    total_steps: 400000
    num_envs: 16
    warmup_steps: 10000
    start_from: ../policies/mosac_tau_generalist/policy.pt
    critic_warmup_updates: 40000
    exploring_starts: 0.0
    guided_missions: 0.25
    guided_planned: 1.0
    self_imitation_source: planned
    updates_per_step: 0.5
    batch_size: 128
    buffer_size: 500000
    entropy_start: 0.3
    entropy_end: 0.3
    entropy_decay_steps: 250000
    temperature_start: 1.5
    temperature_end: 1.5
    temperature_decay_steps: 100000
    eval_every: 20000
    eval_placements: 5
    checkpoint_every: 20000
    threads: 1
