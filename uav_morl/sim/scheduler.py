"""Which device transmits in a slot, and how much (paper eq. 7–8, DESIGN.md §2).

Among devices with data left and SNR ≥ Σ, the one with the highest SNR is granted the slot (ties: the lowest
index); at most one device per slot. A granted device delivers ``Q·Δt`` with ``Q = min(R, D/Δt)``.
"""

import numba
import numpy as np

NO_GRANT = -1


@numba.njit(cache=True)
def grant(snr_db: np.ndarray, remaining: np.ndarray, threshold_db: float) -> int:
    """Index of the device granted the slot, or ``NO_GRANT`` (eq. 7)."""
    best = -1
    best_snr = -np.inf
    for k in range(snr_db.shape[0]):
        if remaining[k] > 0.0 and snr_db[k] >= threshold_db and snr_db[k] > best_snr:
            best = k
            best_snr = snr_db[k]
    return best


@numba.njit(cache=True)
def delivered(rate: float, remaining: float, slot: float) -> float:
    """Data delivered in one slot by the granted device: ``Q·Δt`` with ``Q = min(R, D/Δt)`` (eq. 8)."""
    return min(rate * slot, remaining)
