"""The four nodes' logic, wired in one process by the in-process bus (no middleware): the graph is the training
MDP step for step, preferences are validated and switch the policy, a late policy resynchronises."""

import json

import numpy as np
import pytest

from graph_support import assert_same_mission, mosac, replay
from msg_adapters import conversions as cv
from msg_adapters.std_msgs import Float32MultiArray, MultiArrayLayout, String
from msg_adapters.transition import parse_transition
from msg_adapters import topics as tp
from uav_morl.nodes.device_node import Devices
from uav_morl.nodes.node import status_dict
from uav_morl.nodes.params import NodeParameterError, load_node_params
from uav_morl.nodes.policy_node import PolicyServer
from uav_morl.nodes.scheduler_node import Scheduler
from uav_morl.nodes.sim_node import Simulator
from uav_morl.references.naive import NaivePolicy
from uav_morl.runtime.local import LocalGraph


def graph(seed=1_000_000, policy=None, preference=(0.5, 0.5), sim=None, **policy_params):
    sim_node = Simulator(load_node_params("sim_node", None, {"seed": seed, **(sim or {})}))
    pol = PolicyServer(load_node_params("policy_node", None, {"preference": list(preference),
                                                              **({"policy": policy} if policy else {}),
                                                              **policy_params}))
    g = LocalGraph([sim_node, Devices(load_node_params("device_node")), Scheduler(load_node_params("scheduler_node")),
                    pol])
    transitions, statuses = [], []
    g.tap(tp.TRANSITION, lambda m: transitions.append(parse_transition(m)))
    g.tap(tp.STATUS, lambda m: statuses.append(status_dict(m)))
    return g, sim_node, pol, transitions, statuses


@pytest.mark.parametrize("seed", [1_000_000, 1_000_007])
def test_graph_reproduces_the_environment_with_mosac(seed):
    g, sim, _, transitions, _ = graph(seed, preference=(0.3, 0.7))
    g.start()
    g.run()
    assert sim.results[0]["arrived"] and sim.counters["timeouts"] == 0
    assert_same_mission(transitions, replay(seed, mosac(lambda n: (0.3, 0.7))))


def test_the_policy_node_decides_the_same_with_its_kernels_uncompiled(monkeypatch):
    # its process runs them as plain Python (NUMBA_DISABLE_JIT, for a quicker start): the same missions
    import uav_morl.nodes.policy_node as policy_node
    for kernel in ("observe_into", "action_mask_into", "battery_to_destination"):
        monkeypatch.setattr(policy_node, kernel, getattr(policy_node, kernel).py_func)
    g, sim, pol, transitions, _ = graph(1_000_004, preference=(0.8, 0.2))
    g.start()
    g.run()
    assert pol.counters["decisions"] == len(transitions) > 10
    assert_same_mission(transitions, replay(1_000_004, mosac(lambda n: (0.8, 0.2))))


def test_graph_reproduces_the_environment_with_naive(scenario):
    g, sim, _, transitions, _ = graph(1_000_003, policy="naive")
    g.start()
    g.run()
    rule = NaivePolicy.for_scenario(scenario, 6)
    assert_same_mission(transitions, replay(1_000_003, lambda n, obs, mask: rule.act(obs, mask)))
    assert sim.results[0]["data"] > 0


def test_preference_switch_mid_mission_follows_the_policy_with_the_new_preference():
    g, sim, _, transitions, _ = graph(1_000_001, preference=(0.0, 1.0))
    g.start()
    g.run(until=lambda: len(transitions) >= 8)
    g.inject(tp.PREFERENCE, cv.preference_message([3.0, 1.0]))        # normalised to (0.75, 0.25)
    g.run()
    switched = next(tr["step"] for tr in transitions if tr["preference"] != [0.0, 1.0])
    assert transitions[switched]["preference"] == [0.75, 0.25]
    assert switched >= 8
    expected = replay(1_000_001, mosac(lambda n: (0.0, 1.0) if n < switched else (0.75, 0.25)))
    assert_same_mission(transitions, expected)
    unswitched = replay(1_000_001, mosac(lambda n: (0.0, 1.0)))
    assert [t["action"] for t in transitions] != [u["action"] for u in unswitched]


@pytest.mark.parametrize("data, reason", [([float("nan"), 1.0], "finite"), ([-0.5, 1.5], "non-negative"),
                                          ([1.0], "2 numbers"), ([0.2, 0.3, 0.5], "2 numbers"),
                                          ([0.0, 0.0], "positive sum")])
def test_malformed_preference_is_refused_counted_and_the_last_valid_one_stays(data, reason):
    g, sim, pol, transitions, statuses = graph(1_000_002, preference=(0.5, 0.5))
    g.start()
    g.run(until=lambda: len(transitions) >= 5)
    g.inject(tp.PREFERENCE, Float32MultiArray(MultiArrayLayout(), data))
    g.run()
    assert pol.counters["preferences_refused"] == 1 and reason in pol.last_refusal
    assert all(tr["preference"] == [0.5, 0.5] for tr in transitions)
    policy_status = [s["uav_morl/policy_node"] for s in statuses if "uav_morl/policy_node" in s]
    assert policy_status[-1]["preferences_refused"] == "1"
    assert sim.results[0]["arrived"]
    assert_same_mission(transitions, replay(1_000_002, mosac(lambda n: (0.5, 0.5))))


def test_malformed_commands_and_arrays_are_refused_and_counted():
    g, sim, pol, transitions, _ = graph(1_000_004, policy="naive")
    g.start()
    g.run(until=lambda: len(transitions) >= 3)
    g.inject(tp.UAV_CMD, String("not json"))
    g.inject(tp.UAV_CMD, String('{"slot": "x", "action": 1}'))
    g.inject(tp.DEVICE_COLLECTED, cv.device_array([1.0, 2.0], sim.slot))        # 2 values for K = 6
    g.run()
    assert sim.counters["malformed"] == 3
    assert pol.counters["malformed"] == 1                                         # it hears /devices/collected too
    assert sim.results[0]["arrived"]


def test_masked_command_is_refused_and_the_uav_hovers_or_takes_the_safety_move():
    g, sim, pol, transitions, _ = graph(1_000_005, policy="naive")
    # a policy that always asks to hover — masked once the battery margin is below the hover cost — and asks
    # for the non-existent action 7 whenever the battery is a multiple of 10
    pol.act = lambda obs, mask, w: 7 if round(obs[1] * 100, 3) % 10 == 0 else 0
    g.start()
    g.run()
    refused = [tr for tr in transitions if tr["refused"]]
    assert any(tr["asked"] == 7 for tr in refused) and any(tr["asked"] == 0 for tr in refused)
    for tr in refused:
        assert tr["asked"] >= 5 or tr["mask"][tr["asked"]] == 0
        assert tr["mask"][tr["action"]] == 1                      # what was applied is valid
        assert tr["action"] == 0 or tr["mask"][0] == 0            # hover, unless hovering itself is infeasible
    assert sim.counters["refused"] == len(refused) and sim.results[0]["arrived"]


def test_lockstep_timeout_hovers_when_the_policy_is_silent():
    g, sim, pol, transitions, _ = graph(1_000_006, policy="naive", sim={"command_timeout": 0.25})
    g.nodes.remove(pol)                                           # no policy at all
    g.wake.pop(id(pol))
    sim.p = sim.p.__class__(**{**sim.p.__dict__, "wait_for": ["device_node", "scheduler_node"]})
    g.start()
    g.run()
    assert sim.results[0]["arrived"]                              # the safety controller brings it home
    assert sim.counters["timeouts"] == sim.results[0]["steps"]
    assert transitions[0]["action"] == 0 and transitions[0]["timed_out"]


def test_a_policy_that_joins_late_takes_the_buffers_once_and_then_infers():
    g, sim, pol, transitions, _ = graph(1_000_000, preference=(1.0, 0.0))
    g.nodes.remove(pol)
    g.wake.pop(id(pol))
    sim.p = sim.p.__class__(**{**sim.p.__dict__, "wait_for": ["device_node", "scheduler_node"],
                               "command_timeout": 0.1})
    g.start()
    g.run(until=lambda: len(transitions) >= 30)
    assert sim.counters["timeouts"] == 30
    g.join(pol)
    g.run()
    assert pol.counters["resynchronised"] == 1
    late = [tr for tr in transitions if not tr["timed_out"]]
    assert len(late) > 20 and sim.results[0]["arrived"]
    # from the join on, the observation equals the environment's: replay hovering through the silent slots
    first = late[0]["step"]
    expected = replay(1_000_000, lambda n, obs, mask, d=mosac(lambda n: (1.0, 0.0)): 0 if n < first else d(n, obs, mask))
    assert_same_mission(transitions[: len(expected)], expected[: len(transitions)])


def test_node_parameters_are_validated_naming_node_key_and_value():
    with pytest.raises(NodeParameterError, match=r"sim_node: parameter 'mode'.*'fast'"):
        load_node_params("sim_node", None, {"mode": "fast"})
    with pytest.raises(NodeParameterError, match=r"policy_node: parameter 'preference'"):
        load_node_params("policy_node", None, {"preference": [0.0, 0.0]})
    with pytest.raises(NodeParameterError, match=r"unknown parameter 'sed'"):
        load_node_params("sim_node", None, {"sed": 3})
    with pytest.raises(NodeParameterError, match=r"command_timeout"):
        load_node_params("sim_node", None, {"command_timeout": -1})


def test_real_time_mode_flies_the_same_mission_when_every_command_is_in_time():
    g, sim, _, transitions, _ = graph(1_000_003, policy="naive", sim={"mode": "realtime", "rate_hz": 5.0})
    g.start()
    g.run()
    assert sim.results[0]["arrived"] and sim.counters["timeouts"] == 0
    assert g.now >= sim.results[0]["steps"] / 5.0 - 1e-6             # one slot per 1/rate_hz of (virtual) time
    g2, sim2, _, lockstep, _ = graph(1_000_003, policy="naive")
    g2.start()
    g2.run()
    assert [t["action"] for t in transitions] == [t["action"] for t in lockstep]


def test_missions_follow_one_another_with_fresh_buffers_and_seeds():
    g, sim, _, transitions, _ = graph(1_000_010, policy="naive", sim={"missions": 3})
    g.start()
    g.run()
    assert [r["seed"] for r in sim.results] == [1_000_010, 1_000_011, 1_000_012]
    assert all(r["arrived"] for r in sim.results)
    for m in range(3):
        mine = [t for t in transitions if t["mission"] == m]
        assert [t["step"] for t in mine] == list(range(len(mine)))
        rule_check = replay(1_000_010 + m, lambda n, obs, mask, r=NaivePolicy.for_scenario(sim.scenario, 6): r.act(obs, mask))
        assert_same_mission(mine, rule_check)


def test_non_finite_and_negative_amounts_are_refused_and_a_lost_grant_does_not_stall_the_mission():
    g, sim, pol, transitions, _ = graph(1_000_004, policy="naive")
    devices = g.nodes[1]
    g.start()
    g.run(until=lambda: len(transitions) >= 3)
    g.inject(tp.DEVICE_COLLECTED, cv.device_array([float("nan")] + [0.0] * 5, sim.slot))
    g.inject(tp.DEVICE_COLLECTED, cv.device_array([-5.0] + [0.0] * 5, sim.slot))
    g.inject(tp.GRANT, String('{"slot": 99999, "device": 0, "rate": -700.0}'))
    g.inject(tp.GRANT, String('{"slot": 99999, "device": 0, "rate": NaN}'))
    g.run(until=lambda: len(transitions) >= 6)
    assert sim.counters["malformed"] == 2 and devices.counters["malformed"] == 2
    expected = devices.next_slot
    g.inject(tp.GRANT, String(json.dumps({"slot": expected + 2, "device": -1, "rate": 0.0})))
    g.run(until=lambda: devices.counters["missed_grants"] > 0)
    assert devices.counters["missed_grants"] == 2


def test_each_mission_starts_with_its_own_preference_and_preference_still_switches_in_flight():
    g, sim, pol, transitions, _ = graph(1_000_005, preference=(0.5, 0.5), mission_preferences=[0.0, 1.0, 1.0, 0.0],
                                        sim={"missions": 3, "mission_pause": 0.0})
    g.start()
    g.run(until=lambda: sum(t["mission"] == 2 for t in transitions) >= 5)
    g.inject(tp.PREFERENCE, cv.preference_message([0.5, 0.5]))
    g.run()
    by_mission = [[t["preference"] for t in transitions if t["mission"] == m] for m in range(3)]
    assert set(map(tuple, by_mission[0])) == {(0.0, 1.0)} and set(map(tuple, by_mission[1])) == {(1.0, 0.0)}
    assert by_mission[2][0] == [1.0, 0.0] and by_mission[2][-1] == [0.5, 0.5]    # the last pair, then the message
    assert pol.counters["preferences_accepted"] == 4 and pol.missions_served == 3


@pytest.mark.parametrize("value", [[0.0, 1.0, 1.0], [0.0, 0.0], [1.0, float("nan")], [-1.0, 2.0]])
def test_bad_mission_preferences_are_refused_naming_the_parameter(value):
    with pytest.raises(NodeParameterError, match="mission_preferences"):
        load_node_params("policy_node", None, {"mission_preferences": value})


def test_the_simulator_waits_for_its_peers_writers_as_well_as_their_readers():
    """Discovery matches each pair of endpoints on its own: the simulator starts a mission only once the policy's
    command writer and the devices' collection writer are matched to its readers, not only its writers to theirs."""
    sim = Simulator(load_node_params("sim_node", None, {"wait_for": ["device_node", "scheduler_node", "policy_node"]}))

    class Bus:
        readers = {tp.UAV_POSE: 1, tp.UAV_BATTERY: 1, tp.CHANNEL_SNR: 2}
        writers = {tp.UAV_CMD: 0, tp.DEVICE_COLLECTED: 1}

        def matched(self, topic):
            return self.readers[topic]

        def writers_matched(self, topic):
            return self.writers[topic]

    sim.bus = bus = Bus()
    assert sim.unmatched() == [f"a writer of {tp.UAV_CMD}"]
    bus.writers = {tp.UAV_CMD: 1, tp.DEVICE_COLLECTED: 0}
    bus.readers = {tp.UAV_POSE: 0, tp.UAV_BATTERY: 1, tp.CHANNEL_SNR: 2}
    assert sim.unmatched() == [f"readers of {tp.UAV_POSE} (0 of 1)", f"a writer of {tp.DEVICE_COLLECTED}"]
    bus.writers = {tp.UAV_CMD: 1, tp.DEVICE_COLLECTED: 1}
    bus.readers = {tp.UAV_POSE: 1, tp.UAV_BATTERY: 1, tp.CHANNEL_SNR: 2}
    assert sim.unmatched() == []
    sim.p = sim.p.__class__(**{**sim.p.__dict__, "wait_for": ["device_node", "scheduler_node"]})
    bus.writers = {tp.UAV_CMD: 0, tp.DEVICE_COLLECTED: 1}       # no policy waited for: its writer is not either
    bus.readers = {tp.UAV_POSE: 0, tp.UAV_BATTERY: 0, tp.CHANNEL_SNR: 1}
    assert sim.unmatched() == []
