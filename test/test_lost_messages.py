"""A collection report lost on its way to the policy (its writer not yet matched when a mission starts, as seen
with a graph of mixed runtimes on a loaded machine) costs nothing: the policy takes the devices' account from
/devices/buffers, and the mission is still the environment's step for step."""

from graph_support import assert_same_mission, replay
from msg_adapters import topics as tp
from msg_adapters.transition import parse_transition
from uav_morl.nodes.device_node import Devices
from uav_morl.nodes.params import load_node_params
from uav_morl.nodes.policy_node import PolicyServer
from uav_morl.nodes.scheduler_node import Scheduler
from uav_morl.nodes.sim_node import Simulator
from uav_morl.references.naive import NaivePolicy
from uav_morl.runtime.local import LocalGraph


def test_a_policy_that_misses_collection_reports_takes_the_devices_buffers_and_flies_the_same_mission(scenario):
    seed = 1_000_003
    sim = Simulator(load_node_params("sim_node", None, {"seed": seed}))
    policy = PolicyServer(load_node_params("policy_node", None, {"policy": "naive"}))
    g = LocalGraph([sim, Devices(load_node_params("device_node")), Scheduler(load_node_params("scheduler_node")),
                    policy])
    transitions = []
    g.tap(tp.TRANSITION, lambda m: transitions.append(parse_transition(m)))
    g.start()
    lost = {0, 1, 7}                                  # the reports of these slots never reach the policy
    heard = policy.on_collected

    def on_collected(msg):
        slot = int(msg.layout.dim[0].label[5:])
        if slot not in lost:
            heard(msg)
    handlers = g.handlers[tp.DEVICE_COLLECTED]
    handlers[handlers.index((policy, heard))] = (policy, on_collected)
    g.run()
    assert policy.counters["missed_collections"] == len(lost)
    assert not any(t["timed_out"] for t in transitions) and sim.results[0]["arrived"]
    rule = NaivePolicy.for_scenario(scenario, 6)
    assert_same_mission(transitions, replay(seed, lambda n, obs, mask: rule.act(obs, mask)))
