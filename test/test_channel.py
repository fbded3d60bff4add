"""Channel and scheduler figures computed by hand (DESIGN.md §2)."""

import math

import numpy as np
import pytest

from uav_morl.sim.channel import ChannelParams, path_gain_db, rate, snr_db
from uav_morl.sim.scheduler import NO_GRANT, delivered, grant


@pytest.fixture(scope="module")
def params(scenario):
    return ChannelParams.from_scenario(scenario)


def test_los_at_60_m(params):
    # g = -30 - 10*2.5*log10(60) = -74.45 dB; SNR = 36 - 74.45 + 60 = 21.55 dB; R = 100 log2(1 + 10^2.155)
    snr = snr_db(path_gain_db(60.0, True, 0.0, params), params)
    assert snr == pytest.approx(21.546, abs=1e-3)
    assert rate(snr, params) == pytest.approx(717.0, abs=1.0)


def test_nlos_uses_its_own_constants(params):
    # g = -35 - 10*3.04*log10(60) = -89.06 dB -> SNR = 6.94 dB, below the 15 dB threshold
    snr = snr_db(path_gain_db(60.0, False, 0.0, params), params)
    assert snr == pytest.approx(36 - 35 - 30.4 * math.log10(60) + 60, abs=1e-9)
    assert snr < 15.0


def test_los_range_at_threshold(params):
    # solve 36 - 30 - 25 log10 d + 60 = 15  ->  d = 10^(51/25) = 109.6 m, horizontal sqrt(d^2 - 60^2) = 91.7 m
    d = 10 ** (51 / 25)
    assert d == pytest.approx(109.6, abs=0.1)
    assert snr_db(path_gain_db(d, True, 0.0, params), params) == pytest.approx(15.0, abs=1e-9)
    assert snr_db(path_gain_db(d - 1.0, True, 0.0, params), params) > 15.0
    assert snr_db(path_gain_db(d + 1.0, True, 0.0, params), params) < 15.0
    assert math.sqrt(d * d - 60 * 60) == pytest.approx(91.7, abs=0.1)


def test_shadowing_is_scaled_by_sigma(params):
    base = path_gain_db(100.0, True, 0.0, params)
    assert path_gain_db(100.0, True, 1.0, params) - base == pytest.approx(math.sqrt(2.0))
    base = path_gain_db(100.0, False, 0.0, params)
    assert path_gain_db(100.0, False, -2.0, params) - base == pytest.approx(-2 * math.sqrt(5.0))


def test_grant_serves_highest_snr_above_threshold_with_data():
    snr = np.array([20.0, 25.0, 14.9, 30.0])
    left = np.array([10.0, 10.0, 10.0, 0.0])
    assert grant(snr, left, 15.0) == 1          # device 3 is empty, device 2 is below threshold
    assert grant(snr, np.zeros(4), 15.0) == NO_GRANT
    assert grant(np.array([10.0, 14.0]), np.ones(2), 15.0) == NO_GRANT
    assert grant(np.array([16.0, 16.0]), np.ones(2), 15.0) == 0   # tie: lowest index
    assert grant(np.array([15.0]), np.ones(1), 15.0) == 0          # SNR = threshold is in range


def test_delivery_is_capped_by_the_buffer():
    assert delivered(717.0, 3000.0, 1.0) == 717.0
    assert delivered(717.0, 100.0, 1.0) == 100.0
    assert delivered(717.0, 3000.0, 2.0) == 1434.0
