"""Homing: once no device has data left, only the moves toward p_F remain (a rule of serving, not in the paper).

With every buffer empty nothing more can be collected, so what is left of the mission counts in battery alone, and
the least it can spend is ``b_SC``: any sequence of moves each of which shortens the L1 distance to p_F, then the
arrival ends the mission. Every other action (a hover, a move away) spends more and gains nothing, so a policy held
to the shortening moves is at least as good in both objectives on every mission. The rule narrows the action mask
to those moves and leaves the choice among them (x or y first) to the policy.

Each shortening move is valid whenever the UAV is not yet at p_F: it stays inside the area (it goes toward a point of
it) and keeps the margin ``b − b_SC`` (both fall by one move's cost). The rule reads the observation alone (DESIGN
§2: the buffers as the UAV infers them, the offset to p_F), so the policy server applies it as in-process evaluation
does. It is a rule of serving: training and the choice among snapshots fly the actor without it.
A device block of zeros (a padded slot of a family's batch) holds no data and changes nothing.
"""

import numpy as np

from uav_morl.sim.observation import DEVICE_FEATURES, UAV_FEATURES
from uav_morl.sim.uav import EAST, NORTH, SOUTH, WEST

DATA_LEFT = DEVICE_FEATURES.index("data_left")
DX_DESTINATION = UAV_FEATURES.index("dx_destination")
DY_DESTINATION = UAV_FEATURES.index("dy_destination")


def buffers_empty(obs: np.ndarray) -> np.ndarray:
    """(…) bool: no device of the observation has data left."""
    obs = np.asarray(obs)
    data_left = obs[..., len(UAV_FEATURES) + DATA_LEFT::len(DEVICE_FEATURES)]     # each device block's D^k
    return ~(data_left > 0).any(axis=-1)


def homing_mask(obs: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The action mask narrowed to the moves toward p_F where every buffer is empty; elsewhere ``mask`` itself.

    ``obs`` is (…, 4 + 6K), ``mask`` (…, 5); a row with no valid shortening move (at p_F) keeps its mask."""
    obs, mask = np.asarray(obs), np.asarray(mask)
    empty = buffers_empty(obs)
    if not empty.any():                                  # the common case: data left everywhere, the mask as given
        return mask
    dx, dy = obs[..., DX_DESTINATION], obs[..., DY_DESTINATION]
    toward = np.zeros(mask.shape, bool)
    toward[..., EAST], toward[..., WEST] = dx > 0, dx < 0
    toward[..., NORTH], toward[..., SOUTH] = dy > 0, dy < 0
    valid = mask.astype(bool)
    narrowed = valid & toward
    use = empty & narrowed.any(axis=-1)
    return np.where(use[..., None], narrowed, valid).astype(mask.dtype)

