"""Multi-objective performance indicators on a front of vector returns (paper Sec. IV-A, DESIGN.md §4).

Points are (data fraction, −battery fraction), both to maximise; the reference point is (0, −1).
"""

import numpy as np

REFERENCE_POINT = np.array([0.0, -1.0])


def non_dominated(points: np.ndarray) -> np.ndarray:
    """The Pareto non-dominated subset (eq. 12), duplicates kept once, sorted by the first objective."""
    points = np.unique(np.asarray(points, dtype=np.float64).reshape(-1, 2), axis=0)
    keep = []
    for i, p in enumerate(points):
        dominated = np.any(np.all(points >= p, axis=1) & np.any(points > p, axis=1))
        if not dominated:
            keep.append(i)
    return points[keep]


def covered(front: np.ndarray, points: np.ndarray) -> np.ndarray:
    """For each point, whether some front point is at least as good in every objective (weak dominance)."""
    front, points = np.asarray(front, np.float64).reshape(-1, 2), np.asarray(points, np.float64).reshape(-1, 2)
    return np.array([bool(np.all(front >= p, axis=1).any()) for p in points], dtype=bool)


def hypervolume(points: np.ndarray, reference: np.ndarray = REFERENCE_POINT) -> float:
    """Area dominated by the front and dominating the reference point (2 objectives)."""
    front = non_dominated(points)
    front = front[np.all(front > reference, axis=1)]
    if len(front) == 0:
        return 0.0
    front = front[np.argsort(-front[:, 0])]        # data descending -> energy ascending
    area, previous_y = 0.0, reference[1]
    for x, y in front:
        area += (x - reference[0]) * (y - previous_y)
        previous_y = y
    return float(area)


def sparsity(points: np.ndarray) -> float:
    """Sp = 1/(|J|−1) Σ_m Σ_i (J̃_m(i) − J̃_m(i+1))² on the non-dominated points (lower is denser)."""
    front = non_dominated(points)
    if len(front) < 2:
        return 0.0
    total = sum(float(np.sum(np.diff(np.sort(front[:, m])) ** 2)) for m in range(front.shape[1]))
    return total / (len(front) - 1)


def expected_utility(returns: np.ndarray, weights: np.ndarray) -> float:
    """EUM, the paper's definition: mean over the test weights of w·J^π_w (each weight's own return)."""
    return float(np.mean(np.sum(np.asarray(weights) * np.asarray(returns), axis=1)))


def max_utility(front: np.ndarray, weights: np.ndarray) -> float:
    """morl-baselines' ``expected_utility``: mean over weights of the best w·J over the whole front."""
    return float(np.mean(np.max(np.asarray(weights) @ np.asarray(front).T, axis=1)))


def preference_grid(count: int = 101) -> np.ndarray:
    """W_test = {(i/100, 1 − i/100), i = 0..100}."""
    i = np.arange(count) / (count - 1)
    return np.stack([i, 1.0 - i], axis=1)
