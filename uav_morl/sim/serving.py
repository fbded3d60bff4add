"""Serving points: for a device on a ground cell, the lattice point with the best *mean* SNR to it.

The mean channel (eq. 4 without shadowing) depends on the 3-D distance and on whether the segment is LoS, and LoS
depends on the city only, so a device's serving point is a property of its cell: the LoS lattice point nearest
to it, or the nearest point at all when none is LoS. The full-knowledge planner hovers there
(:func:`uav_morl.references.plans.serving_cells`). Ties go to the nearest point, then to the lowest lattice index.
"""

import numpy as np

from uav_morl.sim.channel import ChannelParams
from uav_morl.sim.world import World


def serving_lattice(world: World, cells: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """(n, 2) lattice indices (i, j) of the serving point of each free cell in ``cells`` (free-cell indices)."""
    s = world.scenario
    ch = ChannelParams.from_scenario(s)
    ni, nj = s.lattice_shape
    ii, jj = np.meshgrid(np.arange(ni), np.arange(nj), indexing="ij")
    x, y = (ii * s.step_length).ravel(), (jj * s.step_length).ravel()
    cells = np.asarray(cells, np.int64)
    out = np.zeros((len(cells), 2), np.int64)
    for start in range(0, len(cells), chunk):
        part = cells[start:start + chunk]
        dx, dy = world.free_xy[part, 0:1], world.free_xy[part, 1:2]
        d = np.sqrt((x - dx) ** 2 + (y - dy) ** 2 + s.altitude ** 2)                  # (n, lattice points)
        log_d = np.log10(d)
        gain = np.where(world.los[part], ch.beta_los - 10.0 * ch.alpha_los * log_d,
                        ch.beta_nlos - 10.0 * ch.alpha_nlos * log_d)                     # mean SNR less a constant
        best = gain >= gain.max(axis=1, keepdims=True) - 1e-9
        u = np.where(best, d, np.inf).argmin(axis=1)
        out[start:start + chunk] = np.stack([u // nj, u % nj], axis=1)
    return out
