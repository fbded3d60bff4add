"""uav_morl: multi-objective UAV data harvesting with MOSAC (see README.md and DESIGN.md)."""

import gymnasium

__version__ = "0.1.0"

if "uav_morl/Harvest-v0" not in gymnasium.registry:
    gymnasium.register(id="uav_morl/Harvest-v0", entry_point="uav_morl.sim.env:HarvestEnv")
