"""Node-graph throughput: lockstep slots/s of the whole graph and the policy server's decision latency, per runtime.

    python benchmarks/bench_graph.py [--missions 5] [--policy all|mosac|onnx|naive] [--runtime all|rclpy|dds|mixed]
                                     [--repeat 1]

Launches the four nodes as separate processes on loopback (as ``uav-morl launch`` does) — every node on rclpy
(Fast DDS), every node over Cyclone DDS, or a mixed graph (simulator and devices over Cyclone, scheduler and
policy on rclpy) — flies ``missions`` lockstep missions as fast as the graph answers, and reports slots/s
measured from the first to the last ``/mission/transition`` (startup excluded) and the policy node's latency
(time from its last needed input to its published command) p50/p99 as it reports them on ``/mission/status``.
For reference, the same missions in one process through the in-process bus (every message still serialised to
CDR and back). ``onnx`` is the shipped MOSAC-τ exported by ``uav-morl export --onnx`` (into a temporary folder) and
served by onnxruntime, ``mosac`` the same policy served by torch. Goals on 2 cores: rclpy at least as fast as
Cyclone DDS; with the ONNX policy ≥ 300 lockstep slots/s and decision p99 ≤ 2 ms.
With ``--repeat N`` the runtimes take turns N times and each row is the run of median slots/s: on a shared machine
the load changes within a minute, and interleaving gives each runtime the same share of it.
"""

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from msg_adapters import topics as tp  # noqa: E402
from uav_morl.nodes.node import Node, status_dict  # noqa: E402
from uav_morl.runtime.launcher import Graph  # noqa: E402

POLICIES = {"mosac": "policies/mosac_tau/policy.pt", "onnx": "policies/mosac_tau/policy.pt", "naive": "naive"}
RUNTIMES = {"rclpy": ("rclpy", {}), "dds": ("dds", {}),
            "mixed": ("dds", {"scheduler_node": "rclpy", "policy_node": "rclpy"})}
"""label → (default runtime, the nodes on another one)."""


class Listener(Node):
    name = "bench_listener"


POLL_SECONDS = 0.05
"""How often the benchmark's listener takes what arrived."""

EXPORTED: dict[str, str] = {}
"""benchmarked policy → the ONNX file it was exported to."""


def policy_overrides(policy: str) -> dict:
    """The policy node's parameters for one benchmarked policy."""
    return {"policy": EXPORTED.get(policy, POLICIES[policy])}


def export(folder: str) -> None:
    """The shipped policy as ONNX, checked against torch on 10 000 mission observations as the command does."""
    from uav_morl.learn.onnx_export import export_onnx
    from uav_morl.scenario import DEFAULT_SCENARIO_FILE, Scenario
    from uav_morl.sim.world import world_for
    out = Path(folder) / "policy.onnx"
    export_onnx(DEFAULT_SCENARIO_FILE.parent / POLICIES["onnx"], out, world_for(Scenario.load()))
    EXPORTED["onnx"] = str(out)


def over_the_wire(policy: str, runtime: str, missions: int, domain: int) -> dict:
    """One graph's run. The benchmark's own listener looks every ``POLL_SECONDS`` (it shares the cores with the
    graph: polling every millisecond took a thousand wake-ups a second from it) and times each slot by its
    ``/mission/transition``'s source timestamp, the simulator's clock when it published the slot, which it
    reads losslessly (keep-all) however many slots came since it last looked."""
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    from cyclonedds._clayer import ddspy_take
    from cyclonedds.core import InstanceState, SampleState, ViewState
    from uav_morl.runtime.dds import DdsParticipant
    dds = DdsParticipant()
    transitions, status = dds.reader(tp.TRANSITION, lossless=True), dds.reader(tp.STATUS)
    listener = Listener()
    listener.start(dds)
    listener.publish_status("listening")
    stamps, latency = [], {}
    every = SampleState.Any | ViewState.Any | InstanceState.Any

    def take_transitions():
        while True:
            got = ddspy_take(transitions._ref, every, 4096)
            if isinstance(got, int):
                raise RuntimeError(f"taking {tp.TRANSITION} failed (DDS code {got})")
            if not got:
                return
            stamps.extend(info.source_timestamp for _, info in got if info.valid_data)

    def take_status():
        nonlocal latency
        for m in status.take(N=64):
            if isinstance(m, tp.TOPICS[tp.STATUS].type):
                s = status_dict(m).get("uav_morl/policy_node", {})
                if "latency_p99_ms" in s:
                    latency = s

    overrides = {"sim_node": {"missions": missions, "wait_for": ["device_node", "scheduler_node", "policy_node",
                                                                 "bench_listener"]},
                 "policy_node": policy_overrides(policy)}
    default, others = RUNTIMES[runtime]
    with open(os.devnull, "w") as quiet, Graph(overrides=overrides, domain=domain, stderr=quiet, runtime=others,
                                               default_runtime=default) as g:
        while g.procs["sim_node"].poll() is None:
            take_transitions()
            take_status()
            time.sleep(POLL_SECONDS)
        time.sleep(0.3)
        take_transitions()
        take_status()
    slots = len(stamps)
    span = (max(stamps) - min(stamps)) / 1e9 if slots > 1 else float("nan")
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
    pol = PolicyServer(load_node_params("policy_node", None, policy_overrides(policy)))
    g = LocalGraph([sim, Devices(load_node_params("device_node")), Scheduler(load_node_params("scheduler_node")), pol])
    g.start()
    start = time.perf_counter()
    g.run()
    slots = sim.counters["slots"]
    return {"slots": slots, "slots_per_s": slots / (time.perf_counter() - start)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--missions", type=int, default=5)
    parser.add_argument("--policy", choices=("all", *POLICIES), default="all")
    parser.add_argument("--runtime", choices=("all", *RUNTIMES), default="all")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each graph, interleaved; the median is shown")
    parser.add_argument("--domain", type=int, default=150, help="first ROS_DOMAIN_ID used (one per graph)")
    args = parser.parse_args()
    policies = list(POLICIES) if args.policy == "all" else [args.policy]
    folder = tempfile.mkdtemp(prefix="bench_graph_")
    if "onnx" in policies:
        export(folder)
    runtimes = list(RUNTIMES) if args.runtime == "all" else [args.runtime]
    print(f"{'policy':8s} {'runtime':16s} {'slots':>6s} {'slots/s':>9s} {'p50 ms':>8s} {'p99 ms':>8s}")
    domain = args.domain
    for policy in policies:
        runs = {runtime: [] for runtime in runtimes}
        for _ in range(args.repeat):
            for runtime in runtimes:
                runs[runtime].append(over_the_wire(policy, runtime, args.missions, domain))
                domain = 150 + (domain - 149) % 50          # stay in 150..199
        for runtime, results in runs.items():
            r = sorted(results, key=lambda x: x["slots_per_s"])[len(results) // 2]
            speeds = ", ".join(f"{x['slots_per_s']:.0f} (p99 {x['p99_ms']:.2f})" for x in results)
            spread = f"  (runs: {speeds})" if len(results) > 1 else ""
            print(f"{policy:8s} {runtime + ', 4 proc':16s} {r['slots']:6d} {r['slots_per_s']:9.0f} "
                  f"{r['p50_ms']:8.2f} {r['p99_ms']:8.2f}{spread}", flush=True)
        r = in_process(policy, args.missions)
        print(f"{policy:8s} {'in-process':16s} {r['slots']:6d} {r['slots_per_s']:9.0f} {'':>8s} {'':>8s}", flush=True)


if __name__ == "__main__":
    main()
