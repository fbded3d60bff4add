# The scenario family of family.yaml (the same members: K 1–16, batteries 70–150, three starts and three
# destinations, nine cities), with half of the missions flown in the base scenario itself, scenario.yaml's
# (base_share): what params/train/mosac_tau_family_continued_gently_base_half.yaml goes on drawing from when it
# continues the gentle continuation's state, to close the gap to the specialist on the default scenario.
/**:
  ros__parameters:
    scenario_file: scenario.yaml
    num_devices: [1, 16]
    battery_capacity: [70.0, 150.0]
    initial_data: [3000.0, 3000.0]
    starts: [120.0, 200.0, 0.0, 0.0, 300.0, 400.0]
    destinations: [520.0, 440.0, 560.0, 780.0, 300.0, 400.0]
    city_files: [city.npz]
    city_seeds: [1, 2, 3, 4, 5, 6, 7, 8]
    base_share: 0.5
