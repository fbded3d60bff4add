# The scenario family a generalist policy trains over (uav_morl/sim/family.py): the scenario of scenario.yaml with
# K, the battery, the start, the destination and the city drawn for each mission. Ranges are [low, high], both
# included; points are x, y pairs in one flat list (a ROS 2 array); every point is on free ground in every city
# listed (the paper's own p_F, on a 20 m roof of city.npz, excepted).
/**:
  ros__parameters:
    scenario_file: scenario.yaml
    num_devices: [1, 16]                                  # K, integers within 1..16
    battery_capacity: [70.0, 150.0]                       # b0, battery units
    initial_data: [3000.0, 3000.0]                        # D0, data units a device
    starts: [120.0, 200.0, 0.0, 0.0, 300.0, 400.0]        # p_I choices
    destinations: [520.0, 440.0, 560.0, 780.0, 300.0, 400.0]   # p_F choices
    city_files: [city.npz]                                # the paper's city
    city_seeds: [1, 2, 3, 4, 5, 6, 7, 8]                  # and eight more (`uav-morl city --seed S`); 101+ are held out
