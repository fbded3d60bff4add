"""Policy backends side by side: torch (.pt) and onnxruntime (.onnx), time to "ready" and decision latency.

    python benchmarks/bench_policy_backend.py [--runs 5] [--rounds 3] [--missions 4] [--policy POLICY.pt]

The ``.onnx`` is exported from ``--policy`` first (``uav-morl export --onnx``, checked on 2 000 observations
here) unless ``--onnx`` names one.

Ready: the policy node started as its own process (``policy_node --runtime dds -p policy:=...``, as ``uav-morl
launch`` starts it), timed from just before the spawn to its "serving ..." line, which it logs as it publishes
"ready" on /mission/status; ``runs`` times per backend, the backends interleaved so that a busy machine weighs on
all alike. The Naive rule (no model) is the floor: the node's own imports, scenario and warm-up; "backend" is what
a policy adds to it.

Latency: the four nodes' logic in one process (the in-process bus), ``rounds`` × ``missions`` missions per backend
on the same placements, interleaved by round: the node's decision latency (last needed input to command, what it
reports on /mission/status) and the policy call inside it (``act``), p50 and p99.
Goals for ONNX: ready ≤ 1 s, p99 ≤ 1 ms.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from uav_morl.nodes.factory import build_node  # noqa: E402
from uav_morl.nodes.params import load_node_params  # noqa: E402
from uav_morl.runtime.local import LocalGraph  # noqa: E402

SHIPPED = ROOT / "params" / "policies" / "mosac_tau" / "policy.pt"
NODE = "import sys; from uav_morl.runtime.main import run_node; sys.exit(run_node('policy_node'))"


def time_to_ready(policy: str, domain: int) -> float:
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain),
           "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    started = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", NODE, "--runtime", "dds", "-p", f"policy:={policy}"], cwd=ROOT,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stderr:
            if "]: serving " in line:
                return time.perf_counter() - started
        raise RuntimeError(f"the policy node for {policy} exited (rc {proc.wait()}) without serving")
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def fly(policy: str, seed: int, missions: int) -> tuple[list[float], list[float]]:
    """Node latencies and ``act`` times (ms) of ``missions`` missions from placement ``seed`` on."""
    overrides = {"sim_node": {"seed": seed, "missions": missions}, "policy_node": {"policy": policy}}
    nodes = [build_node(name, load_node_params(name, None, overrides.get(name)))
             for name in ("sim_node", "device_node", "scheduler_node", "policy_node")]
    server, calls = nodes[-1], []
    act = server.act

    def timed(*args):
        started = time.perf_counter()
        action = act(*args)
        calls.append((time.perf_counter() - started) * 1e3)
        return action

    server.act = timed
    graph = LocalGraph(nodes)
    graph.start()
    graph.run()
    return server.latencies_ms, calls


def percentiles(values) -> str:
    p50, p99 = np.percentile(values, [50, 99])
    return f"{p50:6.3f} {p99:7.3f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default=str(SHIPPED), help="the torch checkpoint (.pt)")
    parser.add_argument("--onnx", default=None, help="its export (default: exported here from --policy)")
    parser.add_argument("--runs", type=int, default=5, help="process starts per backend")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--missions", type=int, default=4, help="missions per backend and round")
    args = parser.parse_args()

    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")), "?")
    print(f"CPU: {cpu}, {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f} at start")
    with tempfile.TemporaryDirectory() as tmp:
        onnx = args.onnx
        if onnx is None:
            from uav_morl.learn.onnx_export import export_onnx
            from uav_morl.scenario import Scenario
            from uav_morl.sim.world import world_for
            done = export_onnx(args.policy, Path(tmp) / "policy.onnx", world_for(Scenario.load()), samples=2_000)
            onnx = str(done.path)
            print(f"exported {args.policy} in {done.seconds:.1f} s: {done.agreement.summary()}")
        backends = {"naive": "naive", "torch": str(Path(args.policy).resolve()), "onnx": onnx}

        ready: dict[str, list[float]] = {name: [] for name in backends}
        for run in range(args.runs):
            for i, (name, policy) in enumerate(backends.items()):
                ready[name].append(time_to_ready(policy, domain=100 + (os.getpid() + 3 * run + i) % 100))
        floor = statistics.median(ready["naive"])
        print(f"\ntime from process start to ready, {args.runs} starts each (s)")
        print(f"{'backend':8} {'median':>7} {'min':>6} {'max':>6} {'over naive':>10}")
        for name, times in ready.items():
            median = statistics.median(times)
            print(f"{name:8} {median:7.2f} {min(times):6.2f} {max(times):6.2f} {median - floor:+10.2f}")
        print(f"torch / onnx: {statistics.median(ready['torch']) / statistics.median(ready['onnx']):.2f}×")

        latency = {name: ([], []) for name in backends}
        for r in range(args.rounds):
            for name, policy in backends.items():
                node, act = fly(policy, 1_000_000 + r * args.missions, args.missions)
                latency[name][0].extend(node)
                latency[name][1].extend(act[1:])             # the first call is the node's warm-up
        print(f"\ndecision latency, {args.rounds * args.missions} missions each (ms)")
        print(f"{'backend':8} {'decisions':>9} {'node p50':>8} {'p99':>7} {'act p50':>8} {'p99':>7}")
        for name, (node, act) in latency.items():
            print(f"{name:8} {len(node):9d}   {percentiles(node)}   {percentiles(act)}")
        ratios = [np.percentile(latency["torch"][i], q) / np.percentile(latency["onnx"][i], q)
                  for i in (0, 1) for q in (50, 99)]
        print("torch / onnx: node p50 {:.1f}×, p99 {:.1f}×; act p50 {:.1f}×, p99 {:.1f}×".format(*ratios))
    return 0


if __name__ == "__main__":
    sys.exit(main())
