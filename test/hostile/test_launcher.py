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
        env = {**os.environ, "ROS_DOMAIN_ID": str(unique_domain())}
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
