"""The air-to-ground channel: path gain, SNR and rate (paper eq. 4–6, DESIGN.md §2).

``g = β_z − 10·α_z·log10(d) + η_z`` with ``η_z ~ N(0, σ_z²)`` drawn fresh per device per slot (block fading);
``SNR_dB = P + g − N``; ``R = B·log2(1 + 10^(SNR_dB/10))`` data units per slot. The paper's eq. (4) omits the
factor 10 of a path-loss exponent in dB; with it, the sanity figures hold (60 m LoS: 21.5 dB, 717 units/slot).

The functions are compiled with numba so the batched simulator and the nodes call the very same code.
"""

import math
from typing import NamedTuple

import numba


class ChannelParams(NamedTuple):
    transmit_power_dbm: float
    noise_power_dbm: float
    bandwidth_factor: float
    alpha_los: float
    alpha_nlos: float
    beta_los: float
    beta_nlos: float
    sigma_los: float
    """Shadowing standard deviation (dB) in LoS: sqrt of the variance."""
    sigma_nlos: float

    @classmethod
    def from_scenario(cls, scenario) -> "ChannelParams":
        return cls(float(scenario.transmit_power_dbm), float(scenario.noise_power_dbm),
                   float(scenario.bandwidth_factor), *scenario.path_loss_exponent, *scenario.gain_at_1m_db,
                   math.sqrt(scenario.shadowing_variance_db2[0]), math.sqrt(scenario.shadowing_variance_db2[1]))


@numba.njit(cache=True)
def path_gain_db(distance: float, los: bool, shadowing: float, p: ChannelParams) -> float:
    """Channel gain in dB (eq. 4); ``shadowing`` is a standard normal draw, scaled here by σ_z."""
    if los:
        return p.beta_los - 10.0 * p.alpha_los * math.log10(distance) + p.sigma_los * shadowing
    return p.beta_nlos - 10.0 * p.alpha_nlos * math.log10(distance) + p.sigma_nlos * shadowing


@numba.njit(cache=True)
def snr_db(gain_db: float, p: ChannelParams) -> float:
    """SNR in dB (eq. 5): P·10^(g/10)/σ² written in dB."""
    return p.transmit_power_dbm + gain_db - p.noise_power_dbm


@numba.njit(cache=True)
def rate(snr: float, p: ChannelParams) -> float:
    """Shannon rate (eq. 6) in data units per slot."""
    return p.bandwidth_factor * math.log2(1.0 + 10.0 ** (snr / 10.0))
