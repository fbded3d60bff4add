"""Bags that are damaged, hostile or cut short: one bad message costs that message, damage is reported where the
file broke, a chunk is not inflated past a limit, and a killed recorder's bag can be made whole again."""

import shutil
import struct
import time
import zlib

import pytest
import zstandard
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from hostile import probe as p
from hostile.support import allocations
from uav_morl.bags.reader import BagDamage, read_bag
from uav_morl.bags.writer import BagWriter

STORE = get_typestore(Stores.ROS2_JAZZY)
MAGIC = b"\x89MCAP0\r\n"


def poses_bag(path, n=400, chunk_size=2048, bad_at=(), close=True):
    """``n`` poses on /uav/pose (x = i), the ones at ``bad_at`` replaced by a pose whose frame is not UTF-8."""
    from msg_adapters.geometry_msgs import PoseStamped
    bag = BagWriter(path, chunk_size=chunk_size)
    for i in range(n):
        cdr = p.pose_stamped(i, float(i), 0.0, frame=p.NOT_UTF8 if i in bad_at else b"map")
        bag.write_raw("/uav/pose", cdr, i, PoseStamped)
    if close:
        bag.close()
    return bag


def chunk_starts(path):
    return [c.chunk_start_offset for c in make_reader(open(path, "rb")).get_summary().chunk_indexes]


def test_an_undecodable_message_costs_that_message_only(tmp_path):
    """Today the first one is taken for damage, and the intact rest of the bag is dropped."""
    path = tmp_path / "b.mcap"
    poses_bag(path, bad_at={50, 51, 300})
    damage, skipped = [], []
    got = [m.msg.pose.position.x for m in read_bag(path, damage=damage, undecodable=skipped)]
    assert not damage
    assert got == [float(i) for i in range(400) if i not in (50, 51, 300)]
    assert [s.log_time_ns for s in skipped] == [50, 51, 300] and "UnicodeDecodeError" in skipped[0].cause


@pytest.fixture(scope="module")
def collected(tmp_path_factory, world):
    from uav_morl.drivers.collect import behaviour, collect
    out = tmp_path_factory.mktemp("collected")
    result = collect(world, behaviour("random", world.scenario, seed=5), episodes=2, out=out, num_envs=1, seed=5,
                     show_progress=False)
    return result["path"]


def rewritten(source, target, extra_at=None, extra=None, change=None):
    """``source``'s messages into ``target``; ``extra`` = (topic, cdr, type) written before message ``extra_at``;
    ``change(i, topic, cdr)`` may replace a message's bytes."""
    from uav_morl.bags.reader import walk
    from mcap.records import Channel, Message
    from msg_adapters.topics import TOPICS
    topics, n = {}, 0
    with BagWriter(target) as bag:
        for record in walk(source):
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            elif isinstance(record, Message):
                topic = topics[record.channel_id]
                if n == extra_at:
                    bag.write_raw(extra[0], extra[1], record.log_time, TOPICS[extra[0]].type)
                cdr = change(n, topic, record.data) if change else record.data
                bag.write_raw(topic, cdr, record.log_time, TOPICS[topic].type)
                n += 1
    return target


def test_an_empty_pose_array_does_not_stop_replay_or_training_from_bags(collected, tmp_path, scenario):
    """Today it crashes ``replay`` and aborts ``train --from-bags``."""
    from uav_morl.bags.transitions import transitions_from_bags
    from uav_morl.rerun.recording import replay
    whole = transitions_from_bags([collected], scenario)
    bad = rewritten(collected, tmp_path / "empty.mcap", extra_at=5, extra=("/devices/positions", p.pose_array(999, [])))
    got = transitions_from_bags([bad], scenario)
    assert len(got) == len(whole) and got.missions == whole.missions
    assert len(got.malformed) == 1 and "empty PoseArray" in got.malformed[0]
    counts = replay(bad, scenario, save=tmp_path / "empty.rrd")
    assert counts["missions"] == 2 and counts["refused"] == 1 and (tmp_path / "empty.rrd").exists()


def test_a_malformed_transition_record_does_not_stop_replay(collected, tmp_path, scenario):
    """Today ``replay`` dies on the first one."""
    from uav_morl.rerun.recording import replay
    bad_ones = {"count": 0}

    def garble(i, topic, cdr):
        if topic == "/mission/transition" and bad_ones["count"] < 3:
            bad_ones["count"] += 1
            return cdr[:-16] if bad_ones["count"] == 1 else cdr.replace(b"slot mission", b"slit mission")
        return cdr
    bad = rewritten(collected, tmp_path / "garbled.mcap", change=garble)
    counts = replay(bad, scenario, save=tmp_path / "garbled.rrd")
    assert counts["refused"] == 3 and counts["slots"] > 10, counts


def test_damage_is_reported_at_the_byte_where_the_file_broke(tmp_path):
    """Today the offset is the read-ahead position: a file broken at byte 0 reports 8 192."""
    path = tmp_path / "b.mcap"
    poses_bag(path)
    data, starts = path.read_bytes(), chunk_starts(path)
    cases = {"garbage.mcap": (b"\x00" * 20_000, 0),
             "no_magic.mcap": (b"XXXX" + data[4:], 0),
             "cut.mcap": (data[: starts[3] + 100], starts[3]),                 # inside the 4th chunk
             "flipped.mcap": (data[: starts[2] + 100] + bytes([data[starts[2] + 100] ^ 0xFF]) + data[starts[2] + 101:],
                              starts[2])}
    for name, (content, where) in cases.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(BagDamage) as err:
            list(read_bag(tmp_path / name))
        assert err.value.offset == where, (name, str(err.value))
        assert f"damaged at byte {where:,} " in str(err.value)


def zstd_chunk_bag(path, inflated: int, declared: int) -> int:
    """A bag whose one chunk holds ``inflated`` zero bytes compressed and says it holds ``declared``."""
    stream = zstandard.ZstdCompressor(level=19).compressobj()
    block, compressed = bytes(1 << 20), b""
    for _ in range(inflated // len(block)):
        compressed += stream.compress(block)
    compressed += stream.flush()
    body = struct.pack("<QQQI", 0, 0, declared, 0) + struct.pack("<I", 4) + b"zstd" + struct.pack("<Q", len(compressed))
    header = struct.pack("<I", 4) + b"ros2" + struct.pack("<I", 4) + b"test"
    content = (MAGIC + struct.pack("<BQ", 0x01, len(header)) + header
               + struct.pack("<BQ", 0x06, len(body) + len(compressed)) + body + compressed)
    path.write_bytes(content)
    return len(content)


def test_a_chunk_is_not_inflated_past_its_declared_size_or_the_limit(tmp_path):
    """An 8 KB bag whose zstd chunk inflates to 256 MiB is reported without being inflated: the reader's peak
    allocation stays far below the chunk (inflating it whole took 68 s and 256 MiB)."""
    size = zstd_chunk_bag(tmp_path / "bomb.mcap", 256 << 20, 256 << 20)
    assert size < 20_000
    zstd_chunk_bag(tmp_path / "liar.mcap", 256 << 20, 4096)            # says 4 KiB, holds 256 MiB
    with allocations() as peak:
        with pytest.raises(BagDamage, match=r"declares 268,435,456 uncompressed bytes, more than the limit"):
            list(read_bag(tmp_path / "bomb.mcap"))
        with pytest.raises(BagDamage, match=r"declares 4,096 uncompressed bytes and inflates to more"):
            list(read_bag(tmp_path / "liar.mcap"))
    assert peak() < 4 << 20, f"{peak():,} bytes allocated"


def killed_recorder_bag(path):
    """What a SIGKILL leaves: the chunks written so far, no summary, no footer (the open chunk is lost)."""
    bag = poses_bag(path, close=False)
    snapshot = path.read_bytes()
    bag._file.close()
    path.write_bytes(snapshot)
    return snapshot


@pytest.mark.parametrize("cut", ["after the last chunk", "inside the last chunk"])
def test_bag_recover_makes_a_killed_recorders_bag_readable_by_rosbags_and_mcap(tmp_path, cut, capsys):
    """Today rosbags' AnyReader reads nothing ("File end magic is invalid")."""
    from uav_morl.cli import main
    killed = tmp_path / "killed.mcap"
    snapshot = killed_recorder_bag(killed)
    if cut == "inside the last chunk":
        killed.write_bytes(snapshot[: chunk_starts_of_unfinished(snapshot)[-1] + 50])
    damage = []
    readable = [m.msg.pose.position.x for m in read_bag(killed, damage=damage)]
    assert damage and 300 < len(readable) < 400
    with pytest.raises(Exception, match="magic"):
        with AnyReader([killed], default_typestore=STORE) as r:
            list(r.messages())
    fixed = tmp_path / "fixed.mcap"
    assert main(["bag", "recover", str(killed), str(fixed)]) == 0
    assert f"{len(readable):,} messages" in capsys.readouterr().out
    with AnyReader([fixed], default_typestore=STORE) as r:
        xs = [r.deserialize(raw, c.msgtype).pose.position.x for c, _, raw in r.messages()]
    assert xs == readable
    reader = make_reader(open(fixed, "rb"))
    assert [STORE.deserialize_cdr(m.data, "geometry_msgs/msg/PoseStamped").pose.position.x
            for _, _, m in reader.iter_messages()] == readable
    summary = reader.get_summary()
    assert summary.statistics.message_count == len(readable)
    assert "offered_qos_profiles" in next(iter(summary.channels.values())).metadata
    assert [m.msg.pose.position.x for m in read_bag(fixed)] == readable            # complete: no damage raised


def chunk_starts_of_unfinished(data: bytes) -> list[int]:
    """Offsets of the chunk records of a bag without a summary, found by walking its records."""
    at, starts = 8, []
    while at + 9 <= len(data):
        opcode, length = struct.unpack_from("<BQ", data, at)
        if opcode == 0x06:
            starts.append(at)
        at += 9 + length
    return starts


def test_bag_recover_refuses_what_is_no_bag_in_one_line(tmp_path, capsys):
    from uav_morl.cli import main
    (tmp_path / "text.mcap").write_text("not a bag")
    assert main(["bag", "recover", str(tmp_path / "text.mcap"), str(tmp_path / "out.mcap")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nothing to recover" in err and "MCAP magic" in err
    assert not (tmp_path / "out.mcap").exists() and list(tmp_path.iterdir()) == [tmp_path / "text.mcap"]
    path = tmp_path / "b.mcap"
    poses_bag(path, n=10)
    assert main(["bag", "recover", str(path), str(path)]) == 2
    shutil.copy(path, tmp_path / "c.mcap")
    assert zlib.crc32((tmp_path / "c.mcap").read_bytes()) == zlib.crc32(path.read_bytes())     # IN untouched


@pytest.mark.graph
def test_bag_recover_on_a_recorder_process_killed_with_sigkill(tmp_path):
    """The recorder node as it runs, fed by the probe over DDS, then SIGKILLed; its bag recovered."""
    import os
    import subprocess
    import sys

    from graph_support import unique_domain
    from uav_morl.bags.recover import recover
    domain = unique_domain()
    path = tmp_path / "rec.mcap"
    probe = p.DdsProbe(domain)
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "CYCLONEDDS_URI": os.environ["CYCLONEDDS_URI"]}
    proc = subprocess.Popen([sys.executable, "-m", "uav_morl.runtime.main", "recorder_node", "--runtime", "dds",
                             "-p", f"path:={path}", "-p", "chunk_size:=4096", "-p", "nice:=0",
                             "-p", "topics:=[/uav/pose]"], env=env, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while probe.matched("/uav/pose") < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)
        for i in range(1500):
            assert probe.send("/uav/pose", p.pose_stamped(i, float(i), 0.0))
            if i % 50 == 0:
                time.sleep(0.005)
        time.sleep(1.0)
    finally:
        proc.kill()
        proc.wait(timeout=10)
    damage = []
    kept = [m.msg.pose.position.x for m in read_bag(path, damage=damage)]
    assert damage and len(kept) > 1000
    r = recover(path, tmp_path / "fixed.mcap")
    assert r["messages"] == len(kept) and r["damage"].offset == damage[0].offset
    with AnyReader([tmp_path / "fixed.mcap"], default_typestore=STORE) as reader:
        assert [reader.deserialize(raw, c.msgtype).pose.position.x for c, _, raw in reader.messages()] == kept
    assert sum(1 for _ in make_reader(open(tmp_path / "fixed.mcap", "rb")).iter_messages()) == len(kept)
