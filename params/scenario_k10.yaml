# The demo's other scenario: scenario.yaml with K = 10 devices (MOSAC-ATT's largest test K), the same city, battery
# and points. A generalist policy (params/policies/mosac_tau_generalist) serves it; the specialist refuses it.
# `uav-morl evaluate --params params/scenario_k10.yaml`, `uav-morl launch --params` with a mission file naming it.
/**:
  ros__parameters:
    area_x: 600.0                        # (0, 5000] m, a multiple of step_length
    area_y: 800.0                        # (0, 5000] m, a multiple of step_length
    altitude: 60.0                       # (0, 1000] m, above the tallest building
    step_length: 20.0                    # (0, 500] m; the lattice has at most 40 000 points
    start: [120.0, 200.0]                # on the lattice, inside the area
    destination: [520.0, 440.0]          # on the lattice, inside the area, not the start
    battery_capacity: 100.0              # (0, 1e6] battery units, at least the shortest path's cost
    move_cost: 1.0                       # (0, battery_capacity] battery units
    hover_cost: 0.5                      # (0, battery_capacity] battery units
    num_devices: 10                      # 1..64 devices
    initial_data: 3000.0                 # (0, 1e12] data units per device
    transmit_power_dbm: 36.0             # [-50, 60] dBm
    noise_power_dbm: -60.0               # [-200, 30] dBm
    bandwidth_factor: 100.0              # (0, 1e9] data units per slot per bit/s/Hz
    slot: 1.0                            # (0, 3600] s
    snr_threshold_db: 15.0               # [-50, 100] dB
    path_loss_exponent: [2.5, 3.04]      # LoS, NLoS; each in [1, 10]
    gain_at_1m_db: [-30.0, -35.0]        # LoS, NLoS; each in [-200, 0] dB
    shadowing_variance_db2: [2.0, 5.0]   # LoS, NLoS; each in [0, 100] dB²
    max_steps: 200                       # 1..10 000 slots
    city_file: city.npz                  # written by `uav-morl city --seed 2024`; relative to this folder
