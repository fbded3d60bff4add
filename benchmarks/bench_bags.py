"""Bag throughput: how much recording slows the lockstep graph, and how fast the simulator writes bags.

    python benchmarks/bench_bags.py [--missions 5] [--repeats 3] [--episodes 400]

1. The lockstep graph (4 processes over DDS, Naive policy) flies ``missions`` missions without and with the
   recorder node (every topic), alternately ``repeats`` times; slots/s from the first to the last
   /mission/transition seen by a listener, medians compared. Goal: ≤ 10 % slower.
2. ``collect`` (batched simulator → MCAP) writes ``episodes`` missions with every topic and with ``--lean``
   (positions and transitions only); slots/s to disk. Goal: ≥ 50 000 slots/s.
"""

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from msg_adapters import topics as tp  # noqa: E402
from uav_morl.nodes.node import Node  # noqa: E402
from uav_morl.runtime.launcher import NODES, Graph  # noqa: E402


class Listener(Node):
    name = "bench_listener"


def graph_rate(missions: int, domain: int, record: Path | None) -> float:
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    from uav_morl.runtime.dds import DdsParticipant
    dds = DdsParticipant()
    reader = dds.reader(tp.TRANSITION)
    listener = Listener()
    listener.start(dds)
    listener.publish_status("listening")
    peers = ["device_node", "scheduler_node", "policy_node", "bench_listener"]
    overrides = {"sim_node": {"missions": missions, "wait_for": peers + (["recorder_node"] if record else [])},
                 "policy_node": {"policy": "naive"}}
    nodes = NODES
    if record:
        overrides["recorder_node"] = {"path": str(record)}
        nodes = ("recorder_node",) + NODES
    times = []
    with open(os.devnull, "w") as quiet, Graph(overrides=overrides, domain=domain, stderr=quiet, nodes=nodes) as g:
        while g.procs["sim_node"].poll() is None:
            times += [time.perf_counter() for m in reader.take(N=512) if isinstance(m, tp.TOPICS[tp.TRANSITION].type)]
            time.sleep(0.001)
    return (len(times) - 1) / (times[-1] - times[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--missions", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=400)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        plain_runs, recorded_runs = [], []
        for r in range(args.repeats):
            plain_runs.append(graph_rate(args.missions, 161 + 2 * r, None))
            recorded_runs.append(graph_rate(args.missions, 162 + 2 * r, Path(tmp) / f"graph{r}.mcap"))
        plain, recorded = statistics.median(plain_runs), statistics.median(recorded_runs)
        print(f"lockstep graph, Naive policy: {plain:,.0f} slots/s without the recorder, {recorded:,.0f} with it "
              f"(medians of {args.repeats}: {[round(x) for x in plain_runs]} / {[round(x) for x in recorded_runs]}; "
              f"{(1 - recorded / plain) * 100:.1f} % slower; goal ≤ 10 %)")
        from uav_morl.drivers.collect import behaviour, collect
        from uav_morl.scenario import Scenario
        from uav_morl.sim.world import world_for
        world = world_for(Scenario.load())
        act = behaviour("random", world.scenario)
        for lean in (False, True):
            r = collect(world, act, args.episodes, Path(tmp) / f"c{lean}.mcap", num_envs=32, lean=lean,
                        show_progress=False)
            size = Path(r["path"]).stat().st_size
            print(f"collect ({'lean: positions + transitions' if lean else 'every topic'}): {r['slots']:,} slots, "
                  f"{r['messages']:,} messages, {size / 1e6:.1f} MB in {r['seconds']:.2f} s = "
                  f"{r['slots'] / r['seconds']:,.0f} slots/s (goal ≥ 50 000)")


if __name__ == "__main__":
    main()
