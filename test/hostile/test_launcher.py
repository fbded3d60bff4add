"""``uav-morl launch`` supervises its nodes as ``ros2 launch`` does: a node that cannot start or that dies fails the
launch, named with its error; the policy node is respawned; an interrupted launch does not exit 0; the nodes die
with the launcher, even on SIGKILL. Each test runs the real command, over Cyclone DDS, on a domain of its own."""

import os
import signal
import subprocess
import sys
import tempfile
import time

import pytest

from graph_support import unique_domain, wait_until

pytestmark = pytest.mark.graph
NODE_NAMES = ("sim_node", "device_node", "scheduler_node", "policy_node", "recorder_node", "rerun_node")


class Launch:
    """``python -m uav_morl.cli launch ARGS`` with its stderr in a file, and its node processes."""

    def __init__(self, *args: str):
        self.log = tempfile.TemporaryFile(mode="w+")
        self.domain = unique_domain()
        env = {**os.environ, "ROS_DOMAIN_ID": str(self.domain)}
        self.started = time.monotonic()
        self.proc = subprocess.Popen([sys.executable, "-m", "uav_morl.cli", "launch", "--runtime", "dds", *args],
                                     env=env, stderr=self.log, stdout=self.log)

    def output(self) -> str:
        self.log.seek(0)
        return self.log.read()

    def children(self) -> dict[str, int]:
        """``{node: pid}`` of the launcher's live children."""
        try:
            with open(f"/proc/{self.proc.pid}/task/{self.proc.pid}/children") as f:
                pids = [int(p) for p in f.read().split()]
        except OSError:
            return {}
        out = {}
        for pid in pids:
            try:
                with open(f"/proc/{pid}/cmdline", "rb") as f:
                    argv = f.read().split(b"\0")
            except OSError:
                continue
            for name in NODE_NAMES:
                if name.encode() in argv:
                    out[name] = pid
        return out

    def wait(self, timeout: float) -> int:
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"the launch still runs after {timeout} s:\n{self.output()[-3000:]}") from None

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        self.log.close()


@pytest.fixture
def launch():
    made = []

    def start(*args):
        made.append(Launch(*args))
        return made[-1]
    yield start
    for one in made:
        one.close()


def alive(pid: int) -> bool:
    """Running (a zombie that nobody reaps yet has died)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_a_node_that_cannot_start_fails_the_launch_within_seconds_naming_it_and_its_error(launch):
    g = launch("--policy", "/nonexistent/policy.pt", "--missions", "1")
    assert g.wait(90) == 2, g.output()
    out = g.output()
    assert "launch: policy_node could not start (exit 2)" in out and "checkpoint not found" in out, out
    assert "starting without policy_node" not in out and "hover" not in out.lower(), out


def test_a_recorder_that_cannot_write_its_bag_fails_the_launch_naming_it(launch, tmp_path):
    g = launch("--record", "/proc/no/such/folder/bag.mcap", "--missions", "1")
    code = g.wait(90)
    out = g.output()
    assert code != 0 and "launch: recorder_node could not start" in out, out


def test_the_policy_node_is_respawned_a_dead_device_node_stops_the_graph_with_an_error(launch):
    g = launch("--missions", "0", "--pace-hz", "10", "--respawn", "policy_node=1")
    assert wait_until(lambda: len(g.children()) == 4, 90, interval=0.2), g.output()
    time.sleep(3.0)
    os.kill(g.children()["policy_node"], signal.SIGKILL)
    assert wait_until(lambda: "policy_node died (killed by SIGKILL" in g.output(), 20, interval=0.2), g.output()
    assert "respawning it (1 of 1)" in g.output()
    assert wait_until(lambda: "policy_node" in g.children(), 20, interval=0.2), g.output()
    assert g.proc.poll() is None, g.output()
    os.kill(g.children()["device_node"], signal.SIGKILL)
    assert g.wait(30) == 1, g.output()
    assert "launch: device_node died (killed by SIGKILL): " in g.output()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_an_interrupted_launch_stops_every_node_and_does_not_exit_0(launch, sig):
    g = launch("--missions", "0", "--pace-hz", "10")
    assert wait_until(lambda: len(g.children()) == 4, 90, interval=0.2), g.output()
    pids = list(g.children().values())
    time.sleep(2.0)
    g.proc.send_signal(sig)
    assert g.wait(30) == 128 + sig, g.output()
    assert f"stopped by {signal.Signals(sig).name}" in g.output()
    assert not [p for p in pids if alive(p)]


def test_the_nodes_die_with_the_launcher_even_when_it_is_killed_outright(launch):
    g = launch("--missions", "0")
    assert wait_until(lambda: len(g.children()) == 4, 90, interval=0.2), g.output()
    pids = g.children()
    g.proc.kill()
    g.proc.wait()
    assert wait_until(lambda: not any(alive(p) for p in pids.values()), 10, interval=0.2), \
        {n: p for n, p in pids.items() if alive(p)}


def _slots(output: str) -> int:
    line = next(x for x in output.splitlines() if "counters: slots" in x)
    return int(line.split("counters: slots", 1)[1].split(",", 1)[0])


def _wait_until_flying(g: Launch, monkeypatch) -> None:
    """Until the simulator says its first mission started (it waited for the recorder to announce itself)."""
    from msg_adapters import topics as tp
    from uav_morl.nodes.node import status_dict
    from uav_morl.runtime.dds import DdsParticipant
    monkeypatch.setenv("ROS_DOMAIN_ID", str(g.domain))
    dds = DdsParticipant()
    status = dds.reader(tp.STATUS)

    def started() -> bool:
        for msg in status.take(N=64):
            if isinstance(msg, tp.TOPICS[tp.STATUS].type):
                sim = status_dict(msg).get("uav_morl/sim_node", {})
                if "started" in sim.get("message", ""):
                    return True
        return False
    assert wait_until(started, 90, interval=0.02), g.output()


@pytest.mark.parametrize("runtime", ["dds", "rclpy"])
def test_a_recorder_held_up_for_seconds_still_records_every_mission(launch, tmp_path, scenario, monkeypatch,
                                                                    runtime):
    """A reliable writer waits for a recorder that is not scheduled for seconds (SIGSTOP here, for less than the
    10 s lease after which DDS would drop it), the simulator waits for its acknowledgements before it leaves, and
    the recorder, asked to stop, takes what is still on its way: nothing is lost."""
    from uav_morl.bags.transitions import transitions_from_bags
    bag = tmp_path / "held.mcap"
    g = launch("--record", str(bag), "--policy", "naive", "--missions", "3", "--seed", "1000002",
               "--runtime", runtime)
    _wait_until_flying(g, monkeypatch)
    recorder = g.children()["recorder_node"]
    os.kill(recorder, signal.SIGSTOP)
    time.sleep(4.0)
    os.kill(recorder, signal.SIGCONT)
    assert g.wait(60) == 0, g.output()
    got = transitions_from_bags([bag], scenario)
    assert (got.missions, got.skipped, got.malformed) == (3, 0, [])
    assert len(got) == _slots(g.output())


def test_a_recorder_killed_while_it_closes_its_bag_fails_the_launch_and_says_how_to_recover(launch, tmp_path,
                                                                                           monkeypatch):
    bag = tmp_path / "killed.mcap"
    g = launch("--record", str(bag), "--policy", "naive", "--missions", "1")
    _wait_until_flying(g, monkeypatch)
    recorder = g.children()["recorder_node"]
    os.kill(recorder, signal.SIGSTOP)          # never scheduled again: SIGINT and SIGTERM wait, SIGKILL does not
    assert g.wait(90) == 1, g.output()
    out = g.output()
    assert "recorder_node had to be killed while it closed its output" in out and "uav-morl bag recover" in out, out


def test_the_launcher_gives_every_lossless_node_and_only_those_the_longer_stop():
    from uav_morl.nodes.device_node import Devices
    from uav_morl.nodes.params import PARAMS
    from uav_morl.nodes.policy_node import PolicyServer
    from uav_morl.nodes.recorder_node import Recorder
    from uav_morl.nodes.rerun_node import RerunView
    from uav_morl.nodes.scheduler_node import Scheduler
    from uav_morl.nodes.sim_node import Simulator
    from uav_morl.runtime.launcher import LOSSLESS_NODES
    classes = {cls.name: cls for cls in (Simulator, Devices, Scheduler, PolicyServer, Recorder, RerunView)}
    assert sorted(classes) == sorted(PARAMS)
    assert sorted(LOSSLESS_NODES) == sorted(n for n, cls in classes.items() if cls.lossless)
