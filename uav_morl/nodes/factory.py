"""The node factory: a node's name and its parameters (:mod:`uav_morl.nodes.params`) give the node's logic.

Nodes are imported on demand so that a process builds only its own node: the policy server pulls in torch (or
onnxruntime, for an ``.onnx`` policy), the Rerun view the Rerun SDK, and neither is loaded by the simulator's process.
"""

import os

from uav_morl.nodes.params import PARAMS


def build_node(name: str, params):
    if name == "sim_node":
        from uav_morl.nodes.sim_node import Simulator
        return Simulator(params)
    if name == "device_node":
        from uav_morl.nodes.device_node import Devices
        return Devices(params)
    if name == "scheduler_node":
        from uav_morl.nodes.scheduler_node import Scheduler
        return Scheduler(params)
    if name == "policy_node":
        from uav_morl.nodes.policy_node import PolicyServer
        return PolicyServer(params)
    if name == "recorder_node":
        from uav_morl.nodes.recorder_node import Recorder
        if params.nice:
            os.nice(params.nice)                 # the recorder is not on the lockstep chain: let the chain go first
        return Recorder(params)
    if name == "rerun_node":
        from uav_morl.nodes.rerun_node import RerunView
        return RerunView(params)
    raise ValueError(f"unknown node {name!r}; one of {', '.join(PARAMS)}")
