# The node graph's parameters (ROS 2 parameter file): `uav-morl launch`, `ros2 launch uav_morl mission.launch.py`
# and each node's `--params` read it. Paths are relative to this folder.
/**:
  ros__parameters:
    scenario: scenario.yaml
sim_node:
  ros__parameters:
    seed: 1000000            # mission m flies the placement and shadowing of env.reset(seed=seed + m)
    missions: 1              # then the node exits; 0 = forever
    mode: lockstep           # or realtime (rate_hz slots per second, a missing command means hover)
    rate_hz: 10.0
    pace_hz: 0.0             # lockstep: at most this many slots per second (0 = as fast as the graph answers)
    command_timeout: 0.5     # lockstep: seconds to wait for a slot's command before hovering
    startup_timeout: 30.0
    settle: 0.3
    wait_for: [device_node, scheduler_node, policy_node]
    repeat_seed: false       # true: every mission flies the placement of `seed`
    mission_pause: 0.0       # seconds between missions
    status_every: 10
device_node:
  ros__parameters: {}
scheduler_node:
  ros__parameters: {}
policy_node:
  ros__parameters:
    policy: policies/mosac_tau/policy.pt   # or: naive
    naive_devices: 6
    greedy: true
    preference: [0.5, 0.5]   # [w_data, w_energy] until one arrives on /preference
    seed: 0
    homing: true             # once every buffer is empty, the shortest route home (README, "Homing")
