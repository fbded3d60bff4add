# The harvesting scenario (DESIGN.md §2, paper Sec. IV-B), in ROS 2 parameter format: every node of the graph
# and the trainer read this section. Units: m, dBm, dB, data units, battery units.
/**:
  ros__parameters:
    area_x: 600.0
    area_y: 800.0
    altitude: 60.0
    step_length: 20.0
    start: [120.0, 200.0]
    destination: [520.0, 440.0]
    battery_capacity: 100.0
    move_cost: 1.0
    hover_cost: 0.5
    num_devices: 6
    initial_data: 3000.0
    transmit_power_dbm: 36.0
    noise_power_dbm: -60.0
    bandwidth_factor: 100.0
    slot: 1.0
    snr_threshold_db: 15.0
    path_loss_exponent: [2.5, 3.04]      # LoS, NLoS
    gain_at_1m_db: [-30.0, -35.0]        # LoS, NLoS
    shadowing_variance_db2: [2.0, 5.0]   # LoS, NLoS
    max_steps: 200
    city_file: city.npz                  # written by `uav-morl city --seed 2024`
