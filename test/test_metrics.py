"""Hypervolume, sparsity and the two expected utilities on fronts computed by hand."""

import numpy as np
import pytest

from uav_morl.evaluation.metrics import (expected_utility, hypervolume, max_utility, non_dominated, preference_grid,
                                    sparsity)


def test_hypervolume_by_hand():
    # reference (0, -1); points (data, -battery)
    assert hypervolume(np.array([[1.0, 0.0]])) == pytest.approx(1.0)
    assert hypervolume(np.array([[0.5, -0.5]])) == pytest.approx(0.25)
    # staircase: (1, -0.8) and (0.4, -0.3): 1*0.2 + 0.4*0.5 = 0.4
    assert hypervolume(np.array([[1.0, -0.8], [0.4, -0.3]])) == pytest.approx(0.4)
    # a dominated point and a point outside the reference box add nothing
    assert hypervolume(np.array([[1.0, -0.8], [0.4, -0.3], [0.3, -0.9], [0.0, -0.1]])) == pytest.approx(0.4)
    assert hypervolume(np.zeros((0, 2))) == 0.0


def test_non_dominated_and_sparsity():
    points = np.array([[1.0, -0.8], [0.4, -0.3], [0.3, -0.9], [0.4, -0.3], [0.7, -0.5]])
    front = non_dominated(points)
    assert front.tolist() == [[0.4, -0.3], [0.7, -0.5], [1.0, -0.8]]
    # sorted objective values: data 0.4, 0.7, 1.0 -> 0.09 + 0.09; energy -0.8, -0.5, -0.3 -> 0.09 + 0.04
    assert sparsity(points) == pytest.approx((0.09 + 0.09 + 0.09 + 0.04) / 2)
    assert sparsity(np.array([[0.5, -0.5]])) == 0.0


def test_expected_utilities():
    weights = preference_grid(3)                      # (0, 1), (0.5, 0.5), (1, 0)
    assert weights.tolist() == [[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]]
    returns = np.array([[0.2, -0.3], [0.6, -0.5], [0.9, -0.9]])
    # paper's EUM: mean of w.J_w = (-0.3 + 0.05 + 0.9) / 3
    assert expected_utility(returns, weights) == pytest.approx((-0.3 + 0.05 + 0.9) / 3)
    # morl-baselines' EU: best point per weight: -0.3, max(-0.05, 0.05, 0) = 0.05, 0.9
    assert max_utility(returns, weights) == pytest.approx((-0.3 + 0.05 + 0.9) / 3)
    swapped = returns[::-1]
    assert expected_utility(swapped, weights) < max_utility(swapped, weights)
    assert len(preference_grid()) == 101
