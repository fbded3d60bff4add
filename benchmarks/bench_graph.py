"""Node-graph throughput: lockstep slots/s of the whole graph and the policy server's decision latency.

    python benchmarks/bench_graph.py [--missions 5] [--policy both|mosac|naive]

Launches the four nodes as separate processes over Cyclone DDS on loopback (as ``uav-morl launch`` does), flies
``missions`` lockstep missions as fast as the graph answers, and reports slots/s measured from the first to the
last ``/mission/transition`` (startup excluded) and the policy node's latency (time from its last needed input
to its published command) p50/p99 as it reports them on ``/mission/status``. For reference, the same missions
in one process through the in-process bus (every message still serialised to CDR and back).
Goals on 2 cores: ≥ 200 lockstep slots/s, p99 ≤ 5 ms.
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from msg_adapters import topics as tp  # noqa: E402
from uav_morl.nodes.node import Node, status_dict  # noqa: E402
from uav_morl.runtime.launcher import Graph  # noqa: E402


class Listener(Node):
    name = "bench_listener"


def over_dds(policy: str, missions: int, domain: int) -> dict:
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    from uav_morl.runtime.dds import DdsParticipant
    dds = DdsParticipant()
    transitions, status = dds.reader(tp.TRANSITION), dds.reader(tp.STATUS)
    listener = Listener()
    listener.start(dds)
    listener.publish_status("listening")
    times, slots, latency = [], 0, {}
    overrides = {"sim_node": {"missions": missions, "wait_for": ["device_node", "scheduler_node", "policy_node",
                                                                 "bench_listener"]},
                 "policy_node": {"policy": policy}}
    with open(os.devnull, "w") as quiet, Graph(overrides=overrides, domain=domain, stderr=quiet) as g:
        while g.procs["sim_node"].poll() is None:
            for m in transitions.take(N=512):
                if isinstance(m, tp.TOPICS[tp.TRANSITION].type):
                    times.append(time.perf_counter())
                    slots += 1
            for m in status.take(N=64):
                if isinstance(m, tp.TOPICS[tp.STATUS].type):
                    s = status_dict(m).get("uav_morl/policy_node", {})
                    if "latency_p99_ms" in s:
                        latency = s
            time.sleep(0.001)
        time.sleep(0.3)
        for m in status.take(N=64):
            if isinstance(m, tp.TOPICS[tp.STATUS].type):
                s = status_dict(m).get("uav_morl/policy_node", {})
                if "latency_p99_ms" in s:
                    latency = s
    span = times[-1] - times[0] if len(times) > 1 else float("nan")
    return {"slots": slots, "slots_per_s": (slots - 1) / span, "p50_ms": float(latency.get("latency_p50_ms", "nan")),
            "p99_ms": float(latency.get("latency_p99_ms", "nan"))}


def in_process(policy: str, missions: int) -> dict:
    from uav_morl.nodes.device_node import Devices
    from uav_morl.nodes.params import load_node_params
    from uav_morl.nodes.policy_node import PolicyServer
    from uav_morl.nodes.scheduler_node import Scheduler
    from uav_morl.nodes.sim_node import Simulator
    from uav_morl.runtime.local import LocalGraph
    sim = Simulator(load_node_params("sim_node", None, {"missions": missions}))
    pol = PolicyServer(load_node_params("policy_node", None, {"policy": policy}))
    g = LocalGraph([sim, Devices(load_node_params("device_node")), Scheduler(load_node_params("scheduler_node")), pol])
    g.start()
    start = time.perf_counter()
    g.run()
    slots = sim.counters["slots"]
    return {"slots": slots, "slots_per_s": slots / (time.perf_counter() - start)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--missions", type=int, default=5)
    parser.add_argument("--policy", choices=("both", "mosac", "naive"), default="both")
    args = parser.parse_args()
    policies = {"mosac": "policies/mosac_tau/policy.pt", "naive": "naive"}
    chosen = policies if args.policy == "both" else {args.policy: policies[args.policy]}
    print(f"{'policy':8s} {'runtime':12s} {'slots':>6s} {'slots/s':>9s} {'p50 ms':>8s} {'p99 ms':>8s}")
    for n, (label, policy) in enumerate(chosen.items()):
        r = over_dds(policy, args.missions, 150 + n)
        print(f"{label:8s} {'DDS, 4 proc':12s} {r['slots']:6d} {r['slots_per_s']:9.0f} {r['p50_ms']:8.2f} "
              f"{r['p99_ms']:8.2f}", flush=True)
        r = in_process(policy, args.missions)
        print(f"{label:8s} {'in-process':12s} {r['slots']:6d} {r['slots_per_s']:9.0f} {'':>8s} {'':>8s}", flush=True)


if __name__ == "__main__":
    main()
