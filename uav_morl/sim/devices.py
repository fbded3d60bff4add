"""Ground IoT devices: where they stand and what their buffers hold.

A placement is K distinct free cells drawn uniformly from the episode's generator; a device stands at its
cell's centre on the ground (z = 0). Placements are drawn anew each episode, the city stays fixed.
"""

import numpy as np


def draw_placement(rng: np.random.Generator, num_free: int, num_devices: int) -> np.ndarray:
    """Indices of K distinct free cells, uniformly at random (a fixed order for the episode)."""
    if num_devices > num_free:
        raise ValueError(f"num_devices = {num_devices} exceeds the city's {num_free} free cells")
    return rng.choice(num_free, size=num_devices, replace=False).astype(np.int64)


def placement_from_positions(positions: np.ndarray, free_index: np.ndarray, cell: float) -> np.ndarray:
    """Free-cell indices of devices given as ground coordinates (x, y); each must lie on a free cell.

    ``free_index[ix, iy]`` is the free-cell index of cell (ix, iy), or −1 for a building cell.
    """
    positions = np.asarray(positions, dtype=np.float64)
    if positions.ndim != 2 or positions.shape[1] < 2:
        raise ValueError(f"device positions must have shape (K, 2), got {positions.shape}")
    cells = np.floor(positions[:, :2] / cell).astype(np.int64)
    out = np.empty(len(cells), dtype=np.int64)
    for k, (ix, iy) in enumerate(cells):
        inside = 0 <= ix < free_index.shape[0] and 0 <= iy < free_index.shape[1]
        if not inside or free_index[ix, iy] < 0:
            raise ValueError(f"device position {tuple(positions[k, :2])} is not on a free cell of the city")
        out[k] = free_index[ix, iy]
    if len(set(out.tolist())) != len(out):
        raise ValueError("two devices share a cell")
    return out


class DeviceBuffers:
    """The data each device still holds; the device node's state, and the simulator's in numpy form."""

    def __init__(self, initial: np.ndarray):
        self.initial = np.asarray(initial, dtype=np.float64).copy()
        self.remaining = self.initial.copy()

    def deliver(self, device: int, amount: float) -> float:
        """Take ``amount`` (capped by what is left) from ``device``'s buffer; returns what was taken."""
        if not 0 <= device < len(self.remaining):
            raise IndexError(f"device index {device} out of range 0..{len(self.remaining) - 1}")
        taken = min(float(amount), float(self.remaining[device]))
        self.remaining[device] -= taken
        return taken

    @property
    def collected(self) -> np.ndarray:
        return self.initial - self.remaining
