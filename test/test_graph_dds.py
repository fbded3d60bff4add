"""The node graph as four processes over real Cyclone DDS on loopback.

Each test runs its graph on a DDS domain of its own. The listener here joins the graph as a node named
``test_listener`` (the simulator waits for it like for the others), so no slot is missed.
"""

import json
import signal
import subprocess
import tempfile
import time

import numpy as np
import pytest

from graph_support import assert_same_mission, mosac, replay, unique_domain, wait_until
from msg_adapters import conversions as cv
from msg_adapters.std_msgs import Float32MultiArray, MultiArrayLayout
from msg_adapters.transition import parse_transition
from msg_adapters import topics as tp
from uav_morl.nodes.node import Node, status_dict
from uav_morl.runtime.dds import DdsParticipant, matched_readers
from uav_morl.runtime.launcher import Graph

PEERS = ["device_node", "scheduler_node", "policy_node", "test_listener"]


class Listener(Node):
    name = "test_listener"


class GraphUnderTest:
    def __init__(self, domain, sim=None, policy=None, nodes=None):
        self.log = tempfile.TemporaryFile(mode="w+")
        # the simulator waits for every peer however long a loaded machine takes to start them (its own default
        # is 30 s, then it flies without the missing ones)
        overrides = {"sim_node": {"wait_for": PEERS, "startup_timeout": 300.0, **(sim or {})},
                     "policy_node": policy or {}}
        kwargs = {"nodes": nodes} if nodes else {}
        self.graph = Graph(overrides=overrides, domain=domain, stderr=self.log, **kwargs)
        import os
        os.environ["ROS_DOMAIN_ID"] = str(domain)
        self.dds = DdsParticipant()
        # the mission's topics kept whole until taken (keep-all): a keep-last reader drops slots whenever this
        # process is not scheduled for a while, and the tests compare whole missions
        self.readers = {t: self.dds.reader(t, lossless=t != tp.STATUS) for t in (tp.TRANSITION, tp.STATUS, tp.UAV_CMD)}
        self.dds.writer(tp.PREFERENCE)          # made now, so it is matched while the graph starts (see publish)
        self.messages = {t: [] for t in self.readers}
        listener = Listener()
        listener.start(self.dds)
        self.dds.log = lambda level, text: None
        listener.publish_status("listening")

    def poll(self):
        for topic, reader in self.readers.items():
            self.messages[topic] += [m for m in reader.take(N=512) if isinstance(m, tp.TOPICS[topic].type)]

    @property
    def transitions(self):
        return [parse_transition(m) for m in self.messages[tp.TRANSITION]]

    def publish_preference(self, msg):
        """/preference is volatile: a sample written before the policy node's reader is matched is dropped, and
        a writer made at the moment of writing may not be matched yet on a loaded machine (a flake seen once)."""
        assert wait_until(lambda: self.dds.matched(tp.PREFERENCE) >= 1, 10, self.poll), \
            "the policy node's /preference reader was not matched within 10 s:\n" + self.output()
        self.dds.publish(tp.PREFERENCE, msg)

    def status(self, node):
        found = [status_dict(m)[f"uav_morl/{node}"] for m in self.messages[tp.STATUS]
                 if f"uav_morl/{node}" in status_dict(m)]
        return found[-1] if found else {}

    def finish(self, timeout=90):
        ok = wait_until(lambda: self.graph.procs["sim_node"].poll() is not None, timeout, self.poll)
        time.sleep(0.2)
        self.poll()
        assert ok, "the simulator did not finish:\n" + self.output()
        assert self.graph.procs["sim_node"].returncode == 0, self.output()

    def output(self):
        self.log.seek(0)
        return self.log.read()

    def __enter__(self):
        self.graph.start()
        return self

    # (a GraphUnderTest is also its own listener on the domain)

    def __exit__(self, *exc):
        self.graph.stop()


def test_a_lockstep_graph_reproduces_the_in_process_environment():
    seed = 1_000_004
    with GraphUnderTest(unique_domain(), sim={"seed": seed}, policy={"preference": [0.3, 0.7]}) as g:
        g.finish()
    transitions = g.transitions
    assert transitions and transitions[-1]["terminated"]
    assert not any(tr["timed_out"] or tr["refused"] for tr in transitions), g.output()
    assert_same_mission(transitions, replay(seed, mosac(lambda n: (0.3, 0.7))))


def test_b_a_preference_published_mid_mission_reshapes_the_rest_exactly():
    seed = 1_000_001
    with GraphUnderTest(unique_domain(), sim={"seed": seed, "pace_hz": 40.0},
                        policy={"preference": [0.0, 1.0]}) as g:
        assert wait_until(lambda: len(g.transitions) >= 8, 60, g.poll), g.output()
        g.publish_preference(cv.preference_message([3.0, 1.0]))
        g.finish()
    transitions = g.transitions
    switched = next(tr["step"] for tr in transitions if tr["preference"] != [0.0, 1.0])
    assert switched >= 8 and all(tr["preference"] == [0.75, 0.25] for tr in transitions[switched:])
    assert_same_mission(transitions, replay(seed, mosac(lambda n: (0.0, 1.0) if n < switched else (0.75, 0.25))))
    unswitched = replay(seed, mosac(lambda n: (0.0, 1.0)))
    assert [t["action"] for t in transitions] != [u["action"] for u in unswitched]


def test_c_malformed_preferences_are_refused_logged_counted_and_the_mission_goes_on():
    bad = [[float("nan"), 1.0], [-1.0, 2.0], [0.2, 0.3, 0.5], [0.0, 0.0]]
    with GraphUnderTest(unique_domain(), sim={"seed": 1_000_002, "pace_hz": 40.0},
                        policy={"preference": [0.5, 0.5]}) as g:
        assert wait_until(lambda: len(g.transitions) >= 5, 60, g.poll), g.output()
        for data in bad:
            g.publish_preference(Float32MultiArray(MultiArrayLayout(), data))
        assert wait_until(lambda: g.status("policy_node").get("preferences_refused") == "4", 10, g.poll), \
            g.output()
        g.finish()
    assert all(tr["preference"] == [0.5, 0.5] for tr in g.transitions)
    assert g.transitions[-1]["terminated"]
    log = g.output()
    for reason in ("finite", "non-negative", "must hold 2 numbers", "positive sum"):
        assert f"refused a preference" in log and reason in log, log
    assert g.status("policy_node")["preference"] == "[0.5, 0.5]"


def test_d_the_policy_node_killed_and_restarted_mid_mission():
    with GraphUnderTest(unique_domain(), sim={"seed": 1_000_000, "pace_hz": 30.0, "command_timeout": 0.2},
                        policy={"preference": [1.0, 0.0]}) as g:
        assert wait_until(lambda: len(g.transitions) >= 10, 60, g.poll), g.output()
        g.graph.kill("policy_node")
        assert wait_until(lambda: sum(tr["timed_out"] for tr in g.transitions) >= 3, 30, g.poll), g.output()
        g.graph.start("policy_node")
        g.finish()
    transitions = g.transitions
    timed_out = [tr["step"] for tr in transitions if tr["timed_out"]]
    assert timed_out and transitions[-1]["terminated"]
    resumed = [tr for tr in transitions if tr["step"] > timed_out[-1]]
    assert resumed and not any(tr["timed_out"] for tr in resumed)       # the restarted node commands again
    assert all(tr["action"] == 0 or tr["mask"][0] == 0 for tr in transitions if tr["timed_out"])   # hovered
    assert g.status("policy_node").get("resynchronised") == "1"
    assert int(g.status("sim_node")["timeouts"]) == len(timed_out)


def test_f_a_plain_cyclonedds_participant_hears_the_pose_and_is_heard_on_preference():
    """No project code on this side: the IdlStructs are written here from the ROS message definitions."""
    from dataclasses import dataclass, field

    from cyclonedds.core import Qos, Policy
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.idl import IdlStruct, types
    from cyclonedds.idl.annotations import final
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    @dataclass
    @final
    class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
        sec: types.int32 = 0
        nanosec: types.uint32 = 0

    @dataclass
    @final
    class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
        stamp: Time = field(default_factory=Time)
        frame_id: str = ""

    @dataclass
    @final
    class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
        x: types.float64 = 0.0
        y: types.float64 = 0.0
        z: types.float64 = 0.0

    @dataclass
    @final
    class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
        x: types.float64 = 0.0
        y: types.float64 = 0.0
        z: types.float64 = 0.0
        w: types.float64 = 1.0

    @dataclass
    @final
    class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
        position: Point = field(default_factory=Point)
        orientation: Quaternion = field(default_factory=Quaternion)

    @dataclass
    @final
    class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
        header: Header = field(default_factory=Header)
        pose: Pose = field(default_factory=Pose)

    @dataclass
    @final
    class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
        label: str = ""
        size: types.uint32 = 0
        stride: types.uint32 = 0

    @dataclass
    @final
    class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
        dim: types.sequence[MultiArrayDimension] = field(default_factory=list)
        data_offset: types.uint32 = 0

    @dataclass
    @final
    class Float32MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float32MultiArray_"):
        layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
        data: types.sequence[types.float32] = field(default_factory=list)

    domain = unique_domain()
    qos = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
              Policy.History.KeepLast(10))
    with GraphUnderTest(domain, sim={"seed": 1_000_003, "pace_hz": 30.0, "wait_for": PEERS[:3], "missions": 0},
                        policy={"preference": [0.0, 1.0]}) as g:
        dp = DomainParticipant(domain)                      # the loopback CYCLONEDDS_URI is in the environment
        poses = DataReader(dp, Topic(dp, "rt/uav/pose", PoseStamped), qos=qos)
        writer = DataWriter(dp, Topic(dp, "rt/preference", Float32MultiArray), qos=qos)
        heard = []
        assert wait_until(lambda: len(heard) >= 3, 60, lambda: heard.extend(poses.take(N=64))), g.output()
        assert all(isinstance(p, PoseStamped) and p.pose.position.z == 60.0 and p.header.frame_id == "map"
                   for p in heard)
        assert wait_until(lambda: matched_readers(writer) > 0, 10)
        writer.write(Float32MultiArray(MultiArrayLayout([MultiArrayDimension("objective", 2, 2)]), [1.0, 0.0]))
        assert wait_until(lambda: any(tr["preference"] == [1.0, 0.0] for tr in g.transitions), 20, g.poll), \
            g.output()
        time.sleep(0.3)
    assert "preference now [1.0, 0.0]" in g.output()


def test_cli_preference_and_topics_reach_a_running_graph():
    import os
    import sys
    domain = unique_domain()
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    cli = [sys.executable, "-m", "uav_morl.cli"]
    with GraphUnderTest(domain, sim={"seed": 1_000_005, "pace_hz": 15.0, "missions": 0},      # until stopped
                        policy={"preference": [0.0, 1.0]}) as g:
        assert wait_until(lambda: len(g.transitions) >= 2, 60, g.poll), g.output()
        echo = subprocess.run(cli + ["topics", "echo", "/uav/pose", "--count", "2"], env=env, capture_output=True,
                              text=True, timeout=30)
        poses = [json.loads(line) for line in echo.stdout.splitlines()]
        assert len(poses) == 2 and poses[0]["pose"]["position"]["z"] == 60.0 and poses[0]["header"]["frame_id"] == "map"
        listed = subprocess.run(cli + ["topics", "list"], env=env, capture_output=True, text=True, timeout=30).stdout
        assert "/uav/pose" in listed and "geometry_msgs/msg/PoseStamped" in listed and "/channel/snr" in listed
        sent = subprocess.run(cli + ["preference", "0.8", "0.2"], env=env, capture_output=True, text=True, timeout=30)
        assert sent.returncode == 0 and "normalised [0.8, 0.2]" in sent.stdout, sent.stderr
        assert wait_until(lambda: any(np.allclose(tr["preference"], [0.8, 0.2]) for tr in g.transitions), 20,
                          g.poll), g.output()
        time.sleep(0.3)
    assert "preference now [0.8, 0.2]" in g.output()


def test_launcher_stops_every_node_cleanly_on_ctrl_c():
    import os
    import sys
    domain = unique_domain()
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    launcher = subprocess.Popen([sys.executable, "-m", "uav_morl.cli", "launch", "--missions", "0", "--pace-hz", "20",
                                 "--policy", "naive"], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    dds = DdsParticipant()
    reader = dds.reader(tp.TRANSITION)
    seen = []
    assert wait_until(lambda: len(seen) >= 5, 60, lambda: seen.extend(reader.take(N=64)))
    launcher.send_signal(signal.SIGINT)
    out, _ = launcher.communicate(timeout=20)
    assert launcher.returncode == 128 + signal.SIGINT, out         # the missions were interrupted: not a success
    children = subprocess.run(["pgrep", "-f", f"uav_morl.runtime.main .*"], capture_output=True, text=True).stdout
    mine = [pid for pid in children.split() if f"ROS_DOMAIN_ID={domain}" in _environ_of(pid)]
    assert not mine, out


def _environ_of(pid: str) -> str:
    try:
        with open(f"/proc/{pid}/environ", "rb") as fh:
            return fh.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def test_a_dds_runtime_counts_the_writers_matched_to_its_readers(monkeypatch):
    """What the simulator waits for before a mission (``Simulator.unmatched``): a peer's writer of each input."""
    from uav_morl.nodes.params import load_node_params
    from uav_morl.nodes.sim_node import Simulator
    from uav_morl.runtime.dds import DdsRuntime
    monkeypatch.setenv("ROS_DOMAIN_ID", str(unique_domain()))
    runtime = DdsRuntime(Simulator(load_node_params("sim_node")))
    assert runtime.writers_matched(tp.UAV_CMD) == 0 and runtime.writers_matched(tp.DEVICE_COLLECTED) == 0
    peer = DdsParticipant()
    peer.writer(tp.UAV_CMD)
    assert wait_until(lambda: runtime.writers_matched(tp.UAV_CMD) == 1, 10)
    assert runtime.writers_matched(tp.DEVICE_COLLECTED) == 0
