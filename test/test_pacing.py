"""When a run is evaluated and when it ends (uav_morl.evaluation.pacing), and the trainer paced by seconds."""

import pytest

from uav_morl.evaluation.pacing import Pacing


def test_by_steps_a_run_is_evaluated_once_per_multiple_and_ends_at_its_steps():
    pacing = Pacing(1000, eval_every=300)
    evaluated, last = [], 0
    for step in range(16, 1001, 16):                         # a batch of 16 environments a call
        if pacing.due(step, 0.0, last, 0.0):
            evaluated.append(step)
            last = step
    assert evaluated == [304, 608, 912]                      # the first call at or past each multiple
    assert not pacing.spent(999, 1e9) and pacing.spent(1000, 0.0)


def test_by_seconds_a_run_is_evaluated_every_so_many_seconds_of_training_and_ends_at_its_budget():
    pacing = Pacing(10**9, eval_seconds=60.0, seconds=600.0)
    assert not pacing.due(10, 59.9, 0, 0.0) and pacing.due(10, 60.0, 0, 0.0)
    assert not pacing.due(20, 119.0, 10, 60.0) and pacing.due(20, 120.5, 10, 60.0)
    assert not pacing.spent(10**6, 599.9) and pacing.spent(10**6, 600.0)


@pytest.mark.parametrize("kwargs, match", [
    ({"steps": 0, "eval_every": 1}, "steps must be a positive integer, got 0"),
    ({"steps": 10}, "give eval_every"),
    ({"steps": 10, "eval_every": True}, "eval_every must be a positive integer, got True"),
    ({"steps": 10, "eval_every": 5, "seconds": float("inf")}, "seconds must be a positive number of seconds"),
    ({"steps": 10, "eval_seconds": -1.0}, "eval_seconds must be a positive number of seconds, got -1.0"),
])
def test_a_bad_pacing_is_refused_naming_the_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Pacing(**kwargs)
