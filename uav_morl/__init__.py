"""uav_morl: multi-objective UAV data harvesting with MOSAC (see README.md and DESIGN.md)."""

import gymnasium

__version__ = "0.1.0"


class UserError(Exception):
    """An error in what the user gave (a parameter file, a checkpoint that does not fit, an environment variable,
    a command-line option): ``uav-morl`` prints its message as one line and exits with status 2, where a bug still
    shows its traceback. Every user-error type of the project derives from it (and from ``ValueError`` where it did
    before). It lives here, at the bottom of the package, so that every layer can raise it."""


if "uav_morl/Harvest-v0" not in gymnasium.registry:
    gymnasium.register(id="uav_morl/Harvest-v0", entry_point="uav_morl.sim.env:HarvestEnv")
