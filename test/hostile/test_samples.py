"""No sample kills a node, no slot stamp stops one, no refusal is echoed whole.

On the in-process bus (the nodes' logic, decoded as DDS would decode it) and over Cyclone DDS with a probe
participant that writes its bytes by hand (:mod:`hostile.probe`): on every topic a node subscribes to, a string
that is not UTF-8, truncated CDR and another type's bytes, latched and not; slots far outside the mission; a 4 MB
preference.
"""

import numpy as np
import pytest

from graph_support import unique_domain
from hostile import probe as p
from hostile.support import DdsGraph, flown, inject, last_status, local_graph, refusals

KINDS = ("non-utf8", "truncated", "wrong-typed")


@pytest.fixture(scope="module")
def clean():
    """The mission the attacked graphs must still fly, unchanged."""
    g = local_graph()
    g.start()
    g.run()
    assert g.by_name["sim_node"].results[0]["arrived"]
    return flown(g)


def test_the_probe_writes_the_bytes_the_messages_serialise_to():
    """The hand-written CDR is the wire format (so its bad variants differ from good messages only where meant)."""
    from msg_adapters import conversions as cv
    assert p.pose_stamped(3, 120.0, 200.0) == cv.uav_pose(120, 200, 60, 3, 1.0).serialize()
    assert p.battery(3, 90.0) == cv.battery_state(90.0, 100.0, 3, 1.0).serialize()
    assert p.device_array([1.0, 2.5], 5) == cv.device_array([1.0, 2.5], 5).serialize()
    assert p.preference([0.5, 0.5]) == cv.preference_message([0.5, 0.5]).serialize()
    assert p.pose_array(4, [(1.0, 2.0)]) == cv.device_poses(np.array([[1.0, 2.0]]), 4, 1.0).serialize()


@pytest.mark.parametrize("topic", list(p.SUBSCRIBERS))
def test_undecodable_samples_on_the_local_bus_are_refused_counted_and_the_mission_flies_on(topic, clean):
    g = local_graph()
    g.start()
    g.run(until=lambda: len(g.transitions) >= 5)
    before = {n: refusals(g.by_name[n]) for n in p.SUBSCRIBERS[topic]}
    for kind in KINDS:
        inject(g, topic, p.hostile(topic)[kind])
    g.run()
    assert flown(g) == clean
    for name in p.SUBSCRIBERS[topic]:
        node = g.by_name[name]
        assert refusals(node) - before[name] == 3, (name, node.counters)
        status = last_status(g, name)
        assert int(status.get("undecodable", 0)) + int(status.get("malformed", 0)) >= 3, status
        assert topic in status["last_input_refused"]


@pytest.mark.parametrize("topic", sorted(p.LATCHED))
def test_latched_undecodable_samples_do_not_stop_a_new_graph(topic, clean):
    """Latched: every node that joins later gets them first, before any good message."""
    g = local_graph()
    for kind in KINDS:
        inject(g, topic, p.hostile(topic)[kind])
    g.start()
    g.run()
    assert flown(g) == clean
    for name in p.SUBSCRIBERS[topic]:
        assert g.by_name[name].counters.get("undecodable", 0) >= 2, g.by_name[name].counters


def test_a_refusal_is_logged_once_per_kind_and_then_rate_limited():
    lines = []
    g = local_graph(log=lambda node, level, text: lines.append((node, text)))
    g.start()
    g.run(until=lambda: len(g.transitions) >= 3)
    for _ in range(50):
        inject(g, "/uav/cmd", p.non_utf8("/uav/cmd"))
        inject(g, "/uav/cmd", p.truncated(p.string_msg(b"x" * 40)))
    g.run()
    about = [text for node, text in lines if node == "sim_node" and "/uav/cmd" in text]
    assert g.by_name["sim_node"].counters["undecodable"] == 100
    assert len(about) == 2, about                      # UnicodeDecodeError once, the truncation once


@pytest.mark.parametrize("attack", ["grant", "snr and buffers", "pose, battery and snr", "positions"])
def test_a_slot_outside_the_mission_is_refused_counted_and_not_adopted(attack, clean):
    """Today: a grant at 1e9 stops all collection, SNR and buffers at 1e9 stop the scheduler, pose, battery and
    SNR at 1e8 stop the policy node, positions at 1e9 restart every node's mission there."""
    g = local_graph()
    g.start()
    g.run(until=lambda: len(g.transitions) >= 4)
    far = {"grant": 10 ** 9, "snr and buffers": 10 ** 9, "pose, battery and snr": 10 ** 8, "positions": 10 ** 9}[attack]
    sent = {"grant": [("/scheduler/grant", p.string_msg(b'{"slot": %d, "device": 0, "rate": 700.0}' % far))],
            "snr and buffers": [("/channel/snr", p.device_array([30.0] * 6, far)),
                                ("/devices/buffers", p.device_array([3000.0] * 6, far))],
            "pose, battery and snr": [("/uav/pose", p.pose_stamped(far, 120.0, 200.0)),
                                      ("/uav/battery", p.battery(far, 90.0)),
                                      ("/channel/snr", p.device_array([30.0] * 6, far))],
            "positions": [("/devices/positions", p.pose_array(far, [(100.0, 100.0)] * 6))]}[attack]
    for topic, cdr in sent:
        inject(g, topic, cdr)
    g.run()
    assert flown(g) == clean
    receivers = {name for topic, _ in sent for name in p.SUBSCRIBERS[topic]}
    for name in receivers:
        assert g.by_name[name].counters["implausible_slots"] >= 1, (name, g.by_name[name].counters)
        assert "implausible_slots" in last_status(g, name)


def test_a_4_mb_preference_is_refused_undecoded_and_a_60_kb_one_quoted_short_on_the_local_bus():
    lines = []
    g = local_graph(log=lambda node, level, text: lines.append(text))
    g.start()
    g.run(until=lambda: len(g.transitions) >= 5)
    inject(g, "/preference", p.preference([0.5] * 1_000_000))
    inject(g, "/preference", p.preference([0.5] * 15_000))              # under the size limit: parsed, refused
    g.run()
    pol = g.by_name["policy_node"]
    assert pol.counters["oversized"] == 1 and pol.counters["preferences_refused"] == 1
    assert max(len(line) for line in lines) < 1000
    status = last_status(g, "policy_node")
    assert max(len(v) for v in status.values()) < 400 and "got 15,000" in status["last_refusal"]
    assert g.by_name["sim_node"].counters["timeouts"] == 0


# ---- over Cyclone DDS ------------------------------------------------------------------------------------------
@pytest.mark.graph
def test_a_probe_on_dds_sends_every_node_bad_samples_and_the_graph_flies_on(clean):
    """Non-UTF-8 strings, truncated CDR and another type's bytes on every topic a node subscribes to, mid-mission
    (today: /preference kills the policy node, /uav/cmd and /mission/status kill the simulator)."""
    expected = dict.fromkeys(("sim_node", "device_node", "scheduler_node", "policy_node"), 0)
    with DdsGraph(unique_domain(), sim={"pace_hz": 30.0}) as g:
        assert g.wait(lambda: len(g.transitions) >= 5, 60), g.output()
        for topic in p.SUBSCRIBERS:
            assert g.wait(lambda: g.probe.matched(topic) >= len(p.SUBSCRIBERS[topic]), 10), (topic, g.output())
            sent = {kind: g.probe.send(topic, p.hostile(topic)[kind]) for kind in KINDS}
            assert sent["non-utf8"] and not sent["truncated"], (topic, sent)   # Cyclone checks framing only
            for name in p.SUBSCRIBERS[topic]:
                expected[name] += sum(sent.values())
        assert g.wait(lambda: all(g.counters(n) >= expected[n] for n in expected), 30), \
            ({n: g.status(n) for n in expected}, g.output())
        assert all(g.alive().values()), g.output()
        g.finish()
    assert [(tuple(t["position"]), int(t["action"]), t["collected"]) for t in g.transitions[-20:]] == clean[-20:]
    assert not any(t["timed_out"] for t in g.transitions), g.output()
    assert "Traceback" not in g.output(), g.output()


@pytest.mark.graph
def test_latched_bad_samples_left_on_the_domain_do_not_stop_a_new_graph(clean):
    """A participant that latched an undecodable /mission/status and /devices/positions before the graph
    started (today: every new graph's simulator dies on the status)."""
    domain = unique_domain()
    poison = p.DdsProbe(domain)
    for topic in sorted(p.LATCHED):
        assert poison.send(topic, p.non_utf8(topic))
    with DdsGraph(domain) as g:
        g.finish()
        status = {n: g.status(n) for n in ("sim_node", "device_node", "scheduler_node", "policy_node")}
    for name in ("sim_node", "device_node", "scheduler_node", "policy_node"):     # status; positions
        assert int(status[name].get("undecodable", 0)) == 1, status[name]
    assert [(tuple(t["position"]), int(t["action"]), t["collected"]) for t in g.transitions[-20:]] == clean[-20:]
    assert not any(t["timed_out"] for t in g.transitions), g.output()


@pytest.mark.graph
def test_a_4_mb_preference_over_dds_is_refused_without_missing_a_slot():
    """Today its text is copied whole into a 5 MB log line and into every later status, and the slot it arrives
    in misses its command (628 ms; the timeout is 0.5 s). Now it is refused undecoded (over 64 KiB), and one of
    60 KB is parsed, refused and quoted short."""
    with DdsGraph(unique_domain(), sim={"pace_hz": 20.0}, policy={"policy": "naive"}) as g:
        assert g.wait(lambda: len(g.transitions) >= 5, 60), g.output()
        assert g.wait(lambda: g.probe.matched("/preference") >= 1, 10), g.output()
        for _ in range(2):
            g.probe.send("/preference", p.preference([0.25] * 1_000_000))
        g.probe.send("/preference", p.preference([0.25] * 15_000))
        assert g.wait(lambda: g.status("policy_node").get("oversized") == "2"
                      and g.status("policy_node").get("preferences_refused") == "1", 30), g.output()
        g.finish()
        policy = g.status("policy_node")
    assert int(g.status("sim_node")["timeouts"]) == 0, g.output()
    assert max(len(line) for line in g.output().splitlines()) < 1000
    assert max(len(v) for v in policy.values()) < 400
    assert float(policy["latency_p99_ms"]) < 500


def test_the_decision_latency_counts_from_the_last_inputs_arrival_queueing_included():
    """Today it is timed from the moment the policy starts deciding: time the input spent waiting behind another
    message's handling is not counted."""
    import json
    import time
    g = local_graph()
    commands = []
    g.tap("/uav/cmd", lambda m: commands.append(json.loads(m.data)))
    slowed = []

    def busy(msg):                            # another node's work between the SNR's arrival and its handling
        if len(slowed) < 5 and len(g.transitions) >= 3:
            slowed.append(msg.header.stamp.sec)
            time.sleep(0.06)
    g.tap("/uav/battery", busy)
    g.start()
    g.run()
    latency = {c["slot"]: c["latency_ms"] for c in commands}
    assert len(slowed) == 5 and all(latency[slot] >= 60 for slot in slowed), (slowed, latency)
    assert g.by_name["sim_node"].counters["timeouts"] == 0


@pytest.mark.graph
def test_topics_echo_skips_a_sample_that_does_not_decode(capsys):
    """Today ``uav-morl topics echo`` dies on it, like the nodes did."""
    import os
    import threading
    import time

    from uav_morl.runtime.tools import echo_topic
    domain = unique_domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    probe = p.DdsProbe(domain)
    done = {}
    thread = threading.Thread(target=lambda: done.setdefault("rc", echo_topic("/uav/pose", count=1, wait=20)))
    thread.start()
    deadline = time.monotonic() + 15
    while probe.matched("/uav/pose") < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert probe.send("/uav/pose", p.pose_stamped(3, 1.0, 2.0, frame=p.NOT_UTF8))
    assert probe.send("/uav/pose", p.pose_stamped(4, 5.0, 6.0))
    thread.join(30)
    captured = capsys.readouterr()
    assert done.get("rc") == 0 and '"x": 5.0' in captured.out, captured
    assert "do not decode (UnicodeDecodeError" in captured.err and "1 sample(s)" in captured.err
