"""The node graph under real rclpy (ROS 2 Jazzy on Fast DDS), as separate processes on loopback, alone and mixed
with Cyclone DDS nodes; an outside rclpy node and an outside parameter client; the executables ``ros2 run`` would
start; nodes that cannot start.

Each graph runs on a domain of its own (150..199). The listener of :class:`GraphUnderTest` (a Cyclone participant
named ``test_listener``, which the simulator waits for) records every slot, so the rclpy graph is watched over the
wire from the other runtime too.
"""

import math
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from graph_support import assert_same_mission, mosac, replay
from msg_adapters import topics as tp
from ros_support import PEERS, PlainRosNode, RosGraphUnderTest, require, ros_domain, wait_until
from uav_morl.references.naive import NaivePolicy
from uav_morl.runtime.launcher import NODES

pytestmark = pytest.mark.graph
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
NAIVE = {"policy": "naive"}


@pytest.fixture(autouse=True)
def _rclpy():
    require("rclpy")


def naive_replay(scenario, seed):
    rule = NaivePolicy.for_scenario(scenario, 6)
    return replay(seed, lambda n, obs, mask: rule.act(obs, mask))


def test_a_the_rclpy_graph_in_lockstep_reproduces_the_in_process_environment():
    seed = 1_000_004
    with RosGraphUnderTest(ros_domain(), sim={"seed": seed}, policy={"preference": [0.3, 0.7]}) as g:
        g.finish()
    transitions = g.transitions
    assert transitions and transitions[-1]["terminated"]
    assert not any(tr["timed_out"] or tr["refused"] for tr in transitions), g.output()
    assert_same_mission(transitions, replay(seed, mosac(lambda n: (0.3, 0.7))))
    log = g.output()                     # the DDS runtime's report, in rclpy's console format
    assert f"[sim_node]: mission 0 (seed {seed}): " in log and "[sim_node]: counters: slots " in log
    assert "Traceback" not in log


@pytest.mark.parametrize("odd, base", [(n, "dds") for n in NODES] + [(n, "rclpy") for n in NODES])
def test_b_each_node_in_turn_on_the_other_runtime_flies_the_same_missions(scenario, odd, base):
    other = "rclpy" if base == "dds" else "dds"
    seeds = (1_000_020, 1_000_021)
    # the simulator knows its own readers are matched, not that the others' are (the devices' writers to the
    # policy, say): across the two middlewares matching takes longer, seconds on a loaded machine, so it settles
    # longer before the first slot
    with RosGraphUnderTest(ros_domain(), runtime={odd: other}, default=base,
                           sim={"seed": seeds[0], "missions": 2, "settle": 2.0}, policy=NAIVE) as g:
        g.finish()
    for m, seed in enumerate(seeds):
        mine = [t for t in g.transitions if t["mission"] == m]
        assert mine and not any(t["timed_out"] for t in mine), g.output()
        assert_same_mission(mine, naive_replay(scenario, seed))


@pytest.mark.parametrize("runtime", ["dds", "rclpy"])
def test_c_a_plain_rclpy_node_joins_late_hears_the_pose_is_heard_and_decodes_the_status(runtime):
    """No project code on this side: rclpy and the common_interfaces message classes."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import Float32MultiArray, MultiArrayDimension, MultiArrayLayout

    domain = ros_domain()
    with RosGraphUnderTest(domain, runtime=runtime, sim={"seed": 1_000_003, "pace_hz": 25.0, "missions": 0,
                                                         "wait_for": PEERS[:3]},
                           policy={"preference": [0.0, 1.0]}) as g:
        assert wait_until(lambda: len(g.transitions) >= 3, 90, g.poll), g.output()   # the first mission flies
        ros = PlainRosNode(domain)
        try:
            joined = time.monotonic()
            poses, statuses = [], []
            ros.node.create_subscription(PoseStamped, "/uav/pose", poses.append, 10)
            ros.node.create_subscription(DiagnosticArray, "/mission/status", statuses.append,
                                         QoSProfile(depth=32, durability=DurabilityPolicy.TRANSIENT_LOCAL))
            writer = ros.node.create_publisher(Float32MultiArray, "/preference", 10)
            assert ros.spin_until(lambda: poses, 2.0), f"no /uav/pose within 2 s of joining:\n{g.output()}"
            heard = time.monotonic() - joined
            assert poses[0].header.frame_id == "map" and poses[0].pose.position.z == 60.0
            assert ros.spin_until(lambda: writer.get_subscription_count() > 0, 2.0 - heard)
            # as `ros2 topic pub -r 10`: a volatile sample written while the reader is still matching this writer
            # may be missed (the writer can see the reader a moment before the reader sees the writer)
            preference = Float32MultiArray(layout=MultiArrayLayout(dim=[MultiArrayDimension(label="objective",
                                                                                            size=2, stride=2)]),
                                           data=[1.0, 0.0])
            ros.node.create_timer(0.1, lambda: writer.publish(preference))
            sent = time.monotonic()
            applied = wait_until(lambda: any(tr["preference"] == [1.0, 0.0] for tr in g.transitions), 2.0,
                                 lambda: (g.poll(), ros.executor.spin_once(timeout_sec=0)))
            assert applied, f"preference not applied within 2 s of publishing:\n{g.output()}"
            assert time.monotonic() - sent <= 2.0

            def sim_status():
                found = [s for m in statuses for s in m.status if s.name == "uav_morl/sim_node"]
                return {kv.key: kv.value for kv in found[-1].values} if found else {}
            # the latched status first (maybe the mission's start, slot 0), then one every 10 slots
            assert ros.spin_until(lambda: int(sim_status().get("slot", 0)) > 0, 5.0), statuses
            values = sim_status()
            assert values["phase"] == "flying" and int(values["slots"]) > 0 and "timeouts" in values
        finally:
            ros.close()


def _set(client_node, executor, node, name, value):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    client = client_node.create_client(SetParameters, f"/{node}/set_parameters")
    assert client.wait_for_service(timeout_sec=10), f"/{node}/set_parameters not offered"
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
    executor.spin_until_future_complete(future, timeout_sec=10)
    client_node.destroy_client(client)
    return future.result().results[0]


def test_d_the_preference_is_set_through_the_parameter_service_validated_as_the_topic_is():
    from rcl_interfaces.srv import DescribeParameters

    domain = ros_domain()
    with RosGraphUnderTest(domain, sim={"seed": 1_000_002, "pace_hz": 25.0, "missions": 0},
                           policy={"preference": [0.5, 0.5]}) as g:
        assert wait_until(lambda: len(g.transitions) >= 3, 90, g.poll), g.output()
        ros = PlainRosNode(domain, "param_client")
        try:
            good = _set(ros.node, ros.executor, "policy_node", "preference", [0.8, 0.2])
            assert good.successful, good.reason
            assert wait_until(lambda: any(np.allclose(tr["preference"], [0.8, 0.2]) for tr in g.transitions),
                              5, g.poll), g.output()
            as_ints = _set(ros.node, ros.executor, "policy_node", "preference", [1, 0])   # ros2 param set "[1, 0]"
            assert as_ints.successful, as_ints.reason
            bad = {"finite": [math.nan, 1.0], "non-negative": [-1.0, 2.0], "must hold 2 numbers": [0.2, 0.3, 0.5],
                   "positive sum": [0.0, 0.0], "Wrong parameter type": "abc"}
            for reason, value in bad.items():
                refused = _set(ros.node, ros.executor, "policy_node", "preference", value)
                assert not refused.successful and reason in refused.reason, (value, refused.reason)
            assert wait_until(lambda: g.status("policy_node").get("preferences_refused") == str(len(bad)), 10,
                              g.poll), g.output()
            read_only = _set(ros.node, ros.executor, "sim_node", "seed", 7)
            assert not read_only.successful and "read-only" in read_only.reason
            client = ros.node.create_client(DescribeParameters, "/sim_node/describe_parameters")
            assert client.wait_for_service(timeout_sec=10)
            future = client.call_async(DescribeParameters.Request(names=["seed", "command_timeout", "wait_for"]))
            ros.executor.spin_until_future_complete(future, timeout_sec=10)
            seed, timeout, wait_for = future.result().descriptors
            assert seed.read_only and seed.integer_range[0].from_value == 0 and "seed" in seed.description
            assert timeout.floating_point_range[0].to_value == 3600.0 and timeout.additional_constraints == "> 0"
            assert wait_for.type == 9                                           # STRING_ARRAY
        finally:
            ros.close()
        time.sleep(0.5)
        g.poll()
        g.graph.procs["sim_node"].send_signal(signal.SIGTERM)      # SIGTERM to the simulator, Ctrl-C to the others
        assert g.graph.procs["sim_node"].wait(timeout=20) == 0, g.output()
    assert all(tr["preference"] in ([0.8, 0.2], [1.0, 0.0], [0.5, 0.5]) for tr in g.transitions)
    assert g.transitions[-1]["preference"] == [1.0, 0.0]
    codes = {n: p.returncode for n, p in g.graph.procs.items()}
    assert all(c == 0 for c in codes.values()), (codes, g.output())
    log = g.output()
    assert "refused a preference on /preference (preferences_refused): preference must be finite" in log
    assert "counters: slots" in log and "Failed to publish" not in log
    assert "Traceback" not in log and "ExternalShutdownException" not in log


def test_e_the_installed_executables_run_under_rclpy_with_ros_args(tmp_path):
    """What ``ros2 run uav_morl NODE --ros-args ...`` starts: ``lib/uav_morl/NODE`` of an install made as colcon
    makes an ament_python package's (``setup.py install`` honours setup.cfg's script folder; pip's wheel install
    would not, and would replace the environment's own uav_morl), here on the SingleThreadedExecutor, the other
    executor the runtime can spin."""
    source, prefix = tmp_path / "src", tmp_path / "install"
    skip = shutil.ignore_patterns(".git", ".venv", "build", "runs", "*.egg-info", "__pycache__", "docs", "bags")
    shutil.copytree(ROOT, source, ignore=skip)
    subprocess.run([sys.executable, "setup.py", "-q", "egg_info", "--egg-base", str(source), "build", "--build-base",
                    str(source / "build"), "install", "--prefix", str(prefix), "--single-version-externally-managed",
                    "--record", str(source / "installed.txt")], cwd=source, check=True, capture_output=True,
                   timeout=300)
    lib = prefix / "lib" / "uav_morl"
    assert all((lib / n).exists() for n in NODES), sorted(p.name for p in lib.iterdir())
    site = next(prefix.glob("lib/python3*/site-packages"))
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain()), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "PYTHONPATH": str(site), "UAV_MORL_EXECUTOR": "single", "OMP_NUM_THREADS": "1"}
    params = os.path.join(ROOT, "params", "mission.yaml")
    args = {"sim_node": ["-p", "sim_node:seed:=7", "-p", "sim_node:missions:=1"],
            "policy_node": ["-p", "policy_node:policy:=naive"]}
    log = open(tmp_path / "log.txt", "w+")
    procs = {n: subprocess.Popen([str(lib / n), "--ros-args", "--params-file", params] + args.get(n, []),
                                 env=env, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT) for n in NODES}
    try:
        assert procs["sim_node"].wait(timeout=120) == 0
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        codes = {n: p.wait(timeout=20) for n, p in procs.items()}
    log.seek(0)
    out = log.read()
    assert all(c == 0 for c in codes.values()), (codes, out)
    assert "[sim_node]: mission 0 (seed 7): " in out and ", arrived" in out, out
    assert "serving Naive" in out and "Traceback" not in out


@pytest.mark.parametrize("runtime", ["rclpy", "dds"])
def test_launch_starts_every_node_recorder_and_rerun_view_included_on_the_runtime_asked_for(tmp_path, runtime):
    from uav_morl.bags.reader import read_bag
    from msg_adapters.transition import parse_transition
    bag, rrd = tmp_path / "mission.mcap", tmp_path / "live.rrd"
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain())}
    done = subprocess.run([sys.executable, "-m", "uav_morl.cli", "launch", "--runtime", runtime, "--record", str(bag),
                           "--rerun", str(rrd), "--policy", "naive", "--seed", "1000006"], env=env,
                          capture_output=True, text=True, timeout=180)
    assert done.returncode == 0, done.stderr
    banner = next(line for line in done.stderr.splitlines() if line.startswith("launch: "))
    for node in ("recorder_node", "rerun_node") + NODES:
        assert f"{node} ({runtime})" in banner, banner
    transitions = [parse_transition(m.msg) for m in read_bag(bag, topics={tp.TRANSITION})]
    assert transitions and transitions[-1]["terminated"] and len(transitions) == transitions[-1]["step"] + 1
    assert rrd.stat().st_size > 10_000 and "Traceback" not in done.stderr
    assert "starting without" not in done.stderr, done.stderr             # the recorder and the view announced


@pytest.mark.parametrize("runtime", ["dds", "rclpy"])
def test_a_node_with_a_bad_parameter_file_says_why_on_one_line_and_the_launcher_stops_the_others(
        tmp_path, runtime):
    bad = tmp_path / "mission.yaml"
    text = open(os.path.join(ROOT, "params", "mission.yaml")).read()
    scenario = os.path.join(ROOT, "params", "scenario.yaml")
    bad.write_text(text.replace("naive_devices: 6", "naive_devices: six")
                   .replace("scenario: scenario.yaml", f"scenario: {scenario}"))
    env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain())}
    # the node on its own: one line naming itself, the key and the value, exit 2
    node = subprocess.run([sys.executable, "-m", "uav_morl.runtime.main", "policy_node", "--runtime", runtime,
                           "--params", str(bad)], env=env, capture_output=True, text=True, timeout=120)
    assert node.returncode == 2 and node.stderr.count("\n") == 1, node.stderr
    assert "policy_node" in node.stderr and "naive_devices" in node.stderr and "six" in node.stderr, node.stderr
    # the launcher checks every node's parameters before it starts any: the same line, nothing started
    started = time.monotonic()
    run = subprocess.run([sys.executable, "-m", "uav_morl.cli", "launch", "--runtime", runtime, "--params", str(bad),
                          "--policy", "naive"], env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and run.stderr.count("\n") == 1, run.stderr
    assert "policy_node" in run.stderr and "naive_devices" in run.stderr and "six" in run.stderr, run.stderr
    assert "Traceback" not in run.stderr and "starting" not in run.stdout
    assert time.monotonic() - started < 30             # refused up front, not after the simulator's startup timeout


@pytest.mark.parametrize("runtime", ["dds", "rclpy"])
def test_an_unknown_node_or_a_bad_discovery_setting_is_refused_on_one_line(runtime):
    main = [sys.executable, "-m", "uav_morl.runtime.main"]
    cases = [(["harvester", "--runtime", runtime], {}, "unknown node 'harvester'"),
             (["sim_node", "--runtime", runtime], {"ROS_DOMAIN_ID": "300"},
              "ROS_DOMAIN_ID must be an integer in 0..232, got '300'"),
             (["sim_node", "--runtime", runtime], {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LAN"},
              "ROS_AUTOMATIC_DISCOVERY_RANGE must be one of LOCALHOST, SUBNET, OFF, SYSTEM_DEFAULT")]
    for argv, env, why in cases:
        run = subprocess.run(main + argv, env={**os.environ, **env}, capture_output=True, text=True, timeout=60)
        assert run.returncode == 2 and run.stderr.count("\n") == 1 and why in run.stderr, run.stderr
