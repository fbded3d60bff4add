"""The observation vector (paper eq. 13–15) and its normalisation.

Layout, ``4 + 6K`` float32 numbers:

=====  ============================================  =======================
index  quantity                                      scale
=====  ============================================  =======================
0      b_SC, battery of the shortest route to p_F    / b0
1      b, remaining battery                          / b0
2, 3   d_x, d_y = p_F − p_n (UAV to destination)     / L = max(area_x, area_y)
then for each device k, in a fixed order (6 numbers):
+0,+1  d_x^k, d_y^k = p_n − p^k                      / L
+2     d^k = ‖p_n − p^k‖₂ (3-D)                      / L
+3     D^k, data left in the buffer                   / D0
+4     SNR^k (dB), this slot's (with shadowing)       (SNR − Σ) / 20 dB, clipped to ±5
+5     ρ^k = 1 if SNR^k ≥ Σ else 0                   1
=====  ============================================  =======================

All entries are O(1): lengths fall in [−1, 1.3], SNRs in about [−2.5, 0.8] (the ±5 clip, 100 dB away from Σ,
only bounds the space: it would take a 40σ shadowing draw).
"""

import numba
import numpy as np

UAV_FEATURES = ("b_sc", "battery", "dx_destination", "dy_destination")
DEVICE_FEATURES = ("dx", "dy", "distance", "data_left", "snr", "reachable")
SNR_SCALE_DB = 20.0
SNR_CLIP = 5.0


def observation_bounds(scenario) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of every entry for the scenario's area and lattice."""
    k = scenario.num_devices
    scale = scenario.length_scale
    ni, nj = scenario.lattice_shape
    route = scenario.move_cost * (ni + nj - 2) / scenario.battery_capacity
    far = np.sqrt(scenario.area_x ** 2 + scenario.area_y ** 2 + scenario.altitude ** 2) / scale
    ax, ay = scenario.area_x / scale, scenario.area_y / scale
    low = [0.0, 0.0, -ax, -ay] + [-ax, -ay, 0.0, 0.0, -SNR_CLIP, 0.0] * k
    high = [route, 1.0, ax, ay] + [ax, ay, far, 1.0, SNR_CLIP, 1.0] * k
    return np.array(low, np.float32), np.array(high, np.float32)


def observation_size(num_devices: int) -> int:
    return len(UAV_FEATURES) + len(DEVICE_FEATURES) * num_devices


def observation_names(num_devices: int) -> list[str]:
    """Name of every observation entry, in order; checkpoints carry it as the observation layout."""
    return list(UAV_FEATURES) + [f"device{k}.{f}" for k in range(num_devices) for f in DEVICE_FEATURES]


@numba.njit(cache=True)
def observe_into(out: np.ndarray, x: float, y: float, battery: float, b_sc: float, remaining: np.ndarray,
                 device_xy: np.ndarray, snr_db: np.ndarray, altitude: float, destination_x: float,
                 destination_y: float, battery_capacity: float, initial_data: float, length_scale: float,
                 threshold_db: float) -> None:
    """Write the observation of a UAV at (x, y, altitude) into ``out``."""
    out[0] = b_sc / battery_capacity
    out[1] = battery / battery_capacity
    out[2] = (destination_x - x) / length_scale
    out[3] = (destination_y - y) / length_scale
    for k in range(remaining.shape[0]):
        base = 4 + 6 * k
        dx = x - device_xy[k, 0]
        dy = y - device_xy[k, 1]
        out[base] = dx / length_scale
        out[base + 1] = dy / length_scale
        out[base + 2] = np.sqrt(dx * dx + dy * dy + altitude * altitude) / length_scale
        out[base + 3] = remaining[k] / initial_data
        out[base + 4] = min(max((snr_db[k] - threshold_db) / SNR_SCALE_DB, -SNR_CLIP), SNR_CLIP)
        out[base + 5] = 1.0 if snr_db[k] >= threshold_db else 0.0
