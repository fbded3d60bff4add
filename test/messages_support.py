"""Example messages shared by the message and bag tests."""

from msg_adapters.transition import transition_message


def example_transition(slot: int = 3, num_devices: int = 2, preference=(0.1, 0.9)):
    k = num_devices
    return transition_message(
        slot=slot, mission=1, step=slot - 1, asked=2, action=1, refused=True, timed_out=False,
        collected=717.25, collected_by_device=[0.0, 717.25] + [0.0] * (k - 2), energy=1.0,
        reward=[717.25 / 18000, -0.01], mask=[1, 1, 0, 1, 1], next_mask=[1, 1, 1, 0, 1],
        position=[120.0, 200.0], next_position=[120.0, 220.0], battery=71.5,
        snr=[15.000000000000002, -3.25] + [1.0] * (k - 2), next_snr=[21.512345678901234, 1e-300] + [2.0] * (k - 2),
        terminated=False, truncated=True, preference=None if preference is None else list(preference))
