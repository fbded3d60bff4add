"""MCAP bags: what the recorder writes is rosbag2-compatible, complete after SIGINT/SIGTERM, readable up
to its last chunk after SIGKILL, and read back by independent readers (mcap's own, rosbags' Jazzy typestore)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from graph_support import unique_domain, wait_until
from msg_adapters import conversions as cv
from msg_adapters.schema import ros2msg, ros_name
from uav_morl.bags.reader import BagDamage, read_bag
from uav_morl.bags.writer import BagWriter
from msg_adapters import topics as tp
from uav_morl.nodes.node import status_dict
from uav_morl.runtime.dds import DdsParticipant, matched_readers
from messages_support import example_transition

STORE = get_typestore(Stores.ROS2_JAZZY)


def test_schemas_are_the_jazzy_field_lists():
    """Our ros2msg text parses, with rosbags, to the same fields as the Jazzy typestore's definitions."""
    from rosbags.typesys import get_types_from_msg
    for spec in tp.TOPICS.values():
        name = ros_name(spec.type)
        text = ros2msg(spec.type)
        parsed = get_types_from_msg(text.split("=" * 80)[0], name)
        assert [f[0] for f in parsed[name][1]] == [f[0] for f in STORE.fielddefs[name][1]], name
        assert text.count("\nMSG: ") == text.count("=" * 80)


def test_a_written_bag_is_read_back_by_mcap_and_rosbags(tmp_path):
    path = tmp_path / "b.mcap"
    msgs = [(tp.UAV_POSE, cv.uav_pose(20.0 * i, 200.0, 60.0, i, 1.0)) for i in range(50)]
    msgs += [(tp.CHANNEL_SNR, cv.device_array([15.5, -3.25], i)) for i in range(50)]
    msgs += [(tp.TRANSITION, example_transition()), (tp.PREFERENCE, cv.preference_message([0.8, 0.2]))]
    with BagWriter(path, chunk_size=1024) as bag:
        for n, (topic, msg) in enumerate(msgs):
            bag.write(topic, msg, 1_000 + n)
    ours = list(read_bag(path))
    assert [(m.topic, m.msg.serialize()) for m in ours] == [(t, m.serialize()) for t, m in msgs]
    reader = make_reader(open(path, "rb"))
    summary = reader.get_summary()
    assert reader.get_header().profile == "ros2" and summary.statistics.message_count == len(msgs)
    assert all(s.encoding == "ros2msg" for s in summary.schemas.values())
    assert all(c.message_encoding == "cdr" and "offered_qos_profiles" in c.metadata
               for c in summary.channels.values())
    assert len(summary.chunk_indexes) > 3 and all(c.compression == "zstd" for c in summary.chunk_indexes)
    with AnyReader([path], default_typestore=STORE) as r:
        decoded = [(c.topic, r.deserialize(raw, c.msgtype)) for c, _, raw in r.messages()]
    assert len(decoded) == len(msgs)
    pose = next(m for t, m in decoded if t == tp.UAV_POSE)
    assert pose.header.frame_id == "map" and pose.pose.position.z == 60.0
    snr = next(m for t, m in decoded if t == tp.CHANNEL_SNR)
    assert snr.layout.dim[0].label == "slot=0" and list(snr.data) == [15.5, -3.25]


def test_a_damaged_bag_is_reported_with_its_file_and_where_it_broke(tmp_path):
    path = tmp_path / "b.mcap"
    with BagWriter(path, chunk_size=2048) as bag:
        for i in range(400):
            bag.write(tp.UAV_POSE, cv.uav_pose(1.0, 2.0, 60.0, i, 1.0), i)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagDamage, match=r"cut\.mcap: damaged at byte [\d,]+ after \d+ messages"):
        list(read_bag(cut))
    damage: list = []
    kept = list(read_bag(cut, damage=damage))
    assert 0 < len(kept) < 400 and damage and damage[0].messages == len(kept)
    assert [m.msg.header.stamp.sec for m in kept] == list(range(len(kept)))        # a prefix, in order
    chunk = make_reader(open(path, "rb")).get_summary().chunk_indexes[2]
    flipped = bytearray(data)
    flipped[chunk.chunk_start_offset + chunk.chunk_length // 2] ^= 0xFF     # inside a chunk's compressed records
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(flipped))
    damage = []
    assert len(list(read_bag(bad, damage=damage))) < 400 and damage


def _recorder(tmp_path, domain, chunk_size):
    """A recorder process at niceness 0: these tests are about what reaches the file, not about scheduling (at its
    default niceness 5 a recorder on a busy machine takes its samples late, and a kill loses those not taken)."""
    path = tmp_path / "rec.mcap"
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    proc = subprocess.Popen([sys.executable, "-m", "uav_morl.runtime.main", "recorder_node", "--runtime", "dds",
                             "-p", f"path:={path}", "-p", f"chunk_size:={chunk_size}", "-p", "nice:=0"], env=env,
                            stderr=subprocess.PIPE, text=True)
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    dds = DdsParticipant()
    status = dds.reader(tp.STATUS)
    heard = []
    assert wait_until(lambda: any("uav_morl/recorder_node" in status_dict(m) for m in heard), 30,
                      lambda: heard.extend(x for x in status.take(N=16) if isinstance(x, tp.TOPICS[tp.STATUS].type)))
    writer = dds.writer(tp.UAV_POSE)
    assert wait_until(lambda: matched_readers(writer) > 0, 10)
    time.sleep(0.5)                  # matched on our side; give the recorder's side the time to match us too
    return proc, path, dds


def _publish(dds, count):
    for i in range(count):
        dds.publish(tp.UAV_POSE, cv.uav_pose(float(i), 0.0, 60.0, i, 1.0))
        if i % 50 == 0:
            time.sleep(0.005)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_stopped_recorder_leaves_a_complete_bag(tmp_path, sig):
    proc, path, dds = _recorder(tmp_path, unique_domain(), 65536)
    _publish(dds, 600)
    dds.flush(5.0)
    time.sleep(0.3)
    proc.send_signal(sig)
    assert proc.wait(timeout=20) == 0, proc.stderr.read()
    poses = [m.msg for m in read_bag(path) if m.topic == tp.UAV_POSE]
    assert [p.pose.position.x for p in poses] == [float(i) for i in range(600)]
    summary = make_reader(open(path, "rb")).get_summary()
    assert summary is not None and summary.statistics.channel_message_counts
    with AnyReader([path], default_typestore=STORE) as r:
        assert sum(1 for c, _, _ in r.messages() if c.topic == tp.UAV_POSE) == 600


@pytest.mark.parametrize("runtime", ["dds", "rclpy"])
def test_a_recorder_interrupted_while_it_starts_leaves_a_complete_empty_bag(tmp_path, monkeypatch, runtime):
    """Ctrl-C after the bag is opened and before the runtime answers signals (its participant still being made)."""
    from uav_morl.runtime import main

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    if runtime == "dds":
        monkeypatch.setattr("uav_morl.runtime.dds.DdsRuntime.__init__", interrupted)
    else:
        monkeypatch.setattr("uav_morl.runtime.ros.RclpyRuntime.__init__", interrupted)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(unique_domain()))
    path = tmp_path / "interrupted.mcap"
    assert main.run_node("recorder_node", ["--runtime", runtime, "-p", f"path:={path}", "-p", "nice:=0"]) == 0
    assert list(read_bag(path)) == []                                  # complete: no damage raised
    summary = make_reader(open(path, "rb")).get_summary()
    assert summary is not None and {c.topic for c in summary.channels.values()} == set(tp.TOPICS)


def test_a_killed_recorder_leaves_a_bag_readable_up_to_its_last_chunk(tmp_path):
    proc, path, dds = _recorder(tmp_path, unique_domain(), 4096)
    _publish(dds, 2000)
    dds.flush(5.0)
    time.sleep(0.5)
    proc.kill()
    proc.wait(timeout=10)
    damage: list = []
    poses = [m.msg.pose.position.x for m in read_bag(path, damage=damage) if m.topic == tp.UAV_POSE]
    assert damage and "damaged at byte" in str(damage[0])
    assert poses == [float(i) for i in range(len(poses))]
    assert len(poses) >= 2000 - 200                # at most the last 4 KiB chunk (~50 poses) and what was in flight


def test_collected_bag_gives_back_the_simulators_transitions_bit_for_bit(tmp_path, world):
    from uav_morl.drivers.collect import behaviour, collect
    from uav_morl.bags.transitions import transitions_from_bags
    produced = {k: [] for k in ("obs", "action", "reward", "next_obs", "terminated", "mask", "next_mask")}
    finished = []

    def keep(obs, action, reward, next_obs, terminated, mask, next_mask):
        for key, value in zip(produced, (obs, action, reward, next_obs, terminated, mask, next_mask)):
            produced[key].append(np.array(value, copy=True))

    act = behaviour("random", world.scenario, seed=3)
    result = collect(world, act, episodes=12, out=tmp_path, num_envs=4, seed=3, show_progress=False,
                     on_transition=keep)
    assert result["missions"] == 12
    got = transitions_from_bags([result["path"]], world.scenario).arrays()
    # what the simulator produced, re-ordered mission by mission as the bag holds them
    env_streams = {k: np.stack(v, axis=1) for k, v in produced.items()}     # (envs, steps, ...)
    missions = []
    for e in range(4):
        start = 0
        for n, done in enumerate(env_streams["terminated"][e]):      # random valid actions always arrive
            if done:
                missions.append((e, start, n + 1))
                start = n + 1
    rebuilt_count = len(got["action"])
    flat = {k: [] for k in produced}
    for e, a, b in missions:
        for k in produced:
            flat[k].append(env_streams[k][e, a:b])
    flat = {k: np.concatenate(v) for k, v in flat.items()}
    # the bag holds the first 12 missions to finish; find each of its missions among the simulator's
    assert rebuilt_count > 12 * 20
    index = {}
    for e, a, b in missions:
        index[env_streams["obs"][e, a].tobytes() + env_streams["obs"][e, a + 1].tobytes()] = (e, a, b)
    pos = 0
    matched = 0
    while pos < rebuilt_count:
        key = got["obs"][pos].tobytes() + got["obs"][pos + 1].tobytes()
        e, a, b = index[key]
        for k in produced:
            assert np.array_equal(got[k][pos:pos + b - a], env_streams[k][e, a:b].astype(got[k].dtype)), k
        pos += b - a
        matched += 1
    assert matched == 12


def test_a_malformed_transition_record_is_refused_counted_and_its_mission_left_out(tmp_path, world):
    from uav_morl.drivers.collect import behaviour, collect
    from uav_morl.bags.transitions import transitions_from_bags
    result = collect(world, behaviour("random", world.scenario, seed=5), episodes=2, out=tmp_path, num_envs=1,
                     seed=5, show_progress=False)
    whole = transitions_from_bags([result["path"]], world.scenario)
    assert whole.missions == 2 and not whole.malformed and whole.skipped == 0
    broken = tmp_path / "broken.mcap"
    seen = 0
    with BagWriter(broken) as bag:
        for m in read_bag(result["path"]):
            if m.topic == tp.TRANSITION:
                seen += 1
                if seen == 3:                                   # the first mission's third slot loses a number
                    m.msg.data = list(m.msg.data)[:-1]
            bag.write(m.topic, m.msg, m.log_time_ns)
    got = transitions_from_bags([broken], world.scenario)
    assert len(got.malformed) == 1 and "broken.mcap" in got.malformed[0] and "numbers" in got.malformed[0]
    first = len(whole) - got.skipped - 1                           # what is left: the second mission, whole
    assert got.missions == 2 and len(got) == first and len(got) > 0
    assert np.array_equal(got.arrays()["obs"], whole.arrays()["obs"][-len(got):])


def test_offline_training_from_bags_uses_the_intact_ones_and_reports_the_damaged(tmp_path, world, tiny_config):
    from uav_morl.drivers.collect import behaviour, collect
    from uav_morl.learn.offline import OfflineTrainer
    bags = tmp_path / "bags"
    for seed in (1, 2):
        collect(world, behaviour("random", world.scenario, seed=seed), episodes=4, out=bags, num_envs=2, seed=seed,
                show_progress=False)
    whole = (bags / "collect_2.mcap").read_bytes()
    (bags / "collect_2.mcap").write_bytes(whole[: len(whole) * 2 // 3])           # a truncated bag
    log = []
    cfg = tiny_config(warmup_steps=0)
    trainer = OfflineTrainer(cfg, world.scenario, tmp_path / "run", bags, log=log.append)
    assert any("collect_2.mcap: damaged at byte" in line for line in log)
    intact = trainer.source["transitions"]
    assert trainer.source["missions"] >= 4 + 1 and len(trainer.buffer) == intact
    assert trainer.batch is not None and trainer.progress.step == 0
    trainer.run(show_progress=False)
    assert trainer.progress.updates == int(cfg.total_steps * cfg.updates_per_step)
    assert (tmp_path / "run" / "policy.pt").exists() and (tmp_path / "run" / "metrics.csv").exists()
    # bags hold no trainer streams and offline training flies no missions: what needs them is refused, by name
    for key, value in (("self_imitation", 1.0), ("guided_missions", 0.5)):
        with pytest.raises(ValueError, match=key):
            OfflineTrainer(tiny_config(**{key: value}), world.scenario, tmp_path / f"refused_{key}", bags)


def test_a_bag_recorded_from_the_graph_gives_back_the_environments_transitions(tmp_path, scenario):
    from uav_morl.bags.transitions import transitions_from_bags
    from uav_morl.references.naive import NaivePolicy
    from uav_morl.sim.env import HarvestEnv
    domain = unique_domain()
    bag = tmp_path / "graph.mcap"
    env_vars = {**os.environ, "ROS_DOMAIN_ID": str(domain)}
    done = subprocess.run([sys.executable, "-m", "uav_morl.cli", "launch", "--record", str(bag), "--policy", "naive",
                           "--seed", "1000002", "--missions", "2"], env=env_vars, capture_output=True, text=True,
                          timeout=180)
    assert done.returncode == 0, done.stderr
    got = transitions_from_bags([bag], scenario).arrays()
    rule = NaivePolicy.for_scenario(scenario, 6)
    env = HarvestEnv()
    expected = {k: [] for k in ("obs", "action", "reward", "next_obs", "terminated", "mask", "next_mask")}
    for seed in (1_000_002, 1_000_003):
        obs, info = env.reset(seed=seed)
        rule.reset()
        over = False
        while not over:
            mask = info["action_mask"]
            a = rule.act(obs, mask)
            nxt, r, term, trunc, info = env.step(a)
            for key, value in zip(expected, (obs, a, r, nxt, term, mask, info["action_mask"])):
                expected[key].append(value)
            obs, over = nxt, term or trunc
    for key, values in expected.items():
        assert np.array_equal(got[key], np.array(values).astype(got[key].dtype)), key


def test_collect_writes_byte_for_byte_the_messages_the_graph_would(tmp_path, world):
    """The vectorised writer's CDR equals serialize() of the messages the conversions build from the same slot,
    across label widths (slots 9 → 10, 99 → 100, ...), and every reader accepts the file: ours (record by
    record), mcap's indexed reader (summary, chunk and message indexes) and rosbags."""
    from msg_adapters.transition import parse_transition
    from uav_morl.drivers.collect import behaviour, collect
    s = world.scenario
    result = collect(world, behaviour("random", s, seed=4), episodes=10, out=tmp_path / "c.mcap", num_envs=3,
                     seed=4, show_progress=False)
    raw = [(ch.topic, m.log_time, m.data) for _, ch, m in make_reader(open(result["path"], "rb")).iter_messages()]
    assert len(raw) == result["messages"] == 10 * 2 + result["slots"] * 6
    ours = list(read_bag(result["path"]))
    assert [(m.topic, m.log_time_ns, m.msg.serialize()) for m in ours] == raw
    checked, slots_seen = 0, set()
    remaining = None
    for m in ours:
        if m.topic == tp.DEVICE_POSITIONS:
            remaining = np.full(s.num_devices, s.initial_data)
        if m.topic != tp.TRANSITION:
            continue
        t = parse_transition(m.msg)
        by_topic = {x.topic: x.msg.serialize() for x in ours if x.log_time_ns == m.log_time_ns}
        expected = {tp.UAV_POSE: cv.uav_pose(*t["position"], s.altitude, t["slot"], s.slot),
                    tp.UAV_BATTERY: cv.battery_state(t["battery"], s.battery_capacity, t["slot"], s.slot),
                    tp.CHANNEL_SNR: cv.device_array(t["snr"], t["slot"]),
                    tp.DEVICE_BUFFERS: cv.device_array(remaining, t["slot"]),
                    tp.DEVICE_COLLECTED: cv.device_array(t["collected_by_device"], t["slot"])}
        for topic, msg in expected.items():
            assert by_topic[topic] == msg.serialize(), (topic, t["slot"])
        remaining = remaining - np.asarray(t["collected_by_device"])
        slots_seen.add(t["slot"])
        checked += 1
    assert checked == result["slots"] and {9, 10, 99, 100} <= slots_seen
    with AnyReader([Path(result["path"])], default_typestore=STORE) as r:
        assert sum(1 for c, _, data in r.messages() if r.deserialize(data, c.msgtype) is not None) == len(raw)
    summary = make_reader(open(result["path"], "rb")).get_summary()
    assert summary.statistics.message_count == len(raw) and len(summary.chunk_indexes) >= 1
    assert sum(summary.statistics.channel_message_counts.values()) == len(raw)
