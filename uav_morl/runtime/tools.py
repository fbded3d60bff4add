"""Looking into a running graph from another terminal, without ROS: ``uav-morl preference``, ``uav-morl topics``.

Both join the domain of ``ROS_DOMAIN_ID`` with the same loopback configuration as the nodes.
"""

import dataclasses
import json
import sys
import time

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.util import duration

from msg_adapters.conversions import parse_preference, preference_message
from msg_adapters.quoting import quote
from msg_adapters.topics import PREFERENCE, TOPICS
from uav_morl.runtime.dds import DdsParticipant, domain_id, matched_readers


def publish_preference(weights: list[float], wait: float = 5.0, out=None) -> int:
    """Publish ``[w_data, w_energy]`` once on /preference, after the policy node has been discovered."""
    out = out or sys.stdout                 # looked up now: a default bound at import would outlive a redirection
    msg = preference_message(weights)
    try:
        w = parse_preference(msg)
        note = f"normalised {w.round(4).tolist()}"
    except ValueError as err:               # sent anyway: the policy node refuses and counts it, by design
        note = f"the policy node will refuse it: {err}"
    p = DdsParticipant()    # a bad ROS_DOMAIN_ID or discovery range: DiscoveryError, one line, status 2
    writer = p.writer(PREFERENCE)
    deadline = time.monotonic() + wait
    while not matched_readers(writer) and time.monotonic() < deadline:
        time.sleep(0.02)
    readers = matched_readers(writer)
    if not readers:
        print(f"no subscriber of {PREFERENCE} on domain {domain_id()} within {wait:g} s; is the graph running "
              f"(same ROS_DOMAIN_ID)?", file=sys.stderr)
        return 1
    writer.write(msg)
    p.flush(2.0)
    print(f"published {list(map(float, weights))} on {PREFERENCE} ({note}) to {readers} subscriber(s), "
          f"domain {domain_id()}", file=out)
    return 0


def list_topics(wait: float = 1.5, out=None) -> int:
    """Topics with a writer on the domain (ROS 2 names and types), discovered for ``wait`` seconds."""
    out = out or sys.stdout
    p = DdsParticipant()
    reader = BuiltinDataReader(p.dp, BuiltinTopicDcpsPublication)
    seen: dict[str, set] = {}
    end = time.monotonic() + wait
    while time.monotonic() < end:
        for s in reader.take(N=256):
            name = getattr(s, "topic_name", None)
            if name and name.startswith("rt/"):
                seen.setdefault(name[2:], set()).add(_ros_type(getattr(s, "type_name", "")))
        time.sleep(0.05)
    if not seen:
        print(f"no ROS 2 topics on domain {domain_id()}; the graph's topics would be:", file=out)
        for name, spec in TOPICS.items():
            print(f"  {name:22s} {_ros_type(spec.type.__idl_typename__)}", file=out)
        return 0
    for name in sorted(seen):
        print(f"{name:22s} {', '.join(sorted(seen[name]))}", file=out)
    return 0


def echo_topic(name: str, count: int = 0, wait: float = 0.0, out=None) -> int:
    """Print each message of one of the graph's topics as JSON (``count`` = 0: until Ctrl-C)."""
    out = out or sys.stdout
    if not name.startswith("/"):
        name = "/" + name
    if name not in TOPICS:
        print(f"unknown topic {quote(name)}; the graph's topics: {', '.join(TOPICS)}", file=sys.stderr)
        return 2
    p = DdsParticipant()
    reader = p.reader(name)
    ws = WaitSet(p.dp)
    ws.attach(ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any))
    printed, skipped = 0, 0
    end = time.monotonic() + wait if wait else None
    try:
        while not count or printed < count:
            if end is not None and time.monotonic() > end:
                break
            ws.wait(duration(seconds=0.2))
            samples, errors = p.take(reader, name, 64)
            if errors and not skipped:                       # said once; counted at the end
                print(f"skipping samples of {name} that do not decode ({type(errors[0]).__name__}: "
                      f"{quote(str(errors[0]))})", file=sys.stderr)
            skipped += len(errors)
            for sample in samples:
                print(json.dumps(dataclasses.asdict(sample), default=str), file=out, flush=True)
                printed += 1
                if count and printed >= count:
                    break
    except KeyboardInterrupt:
        pass
    if skipped:
        print(f"{skipped:,} sample(s) of {name} did not decode and were skipped", file=sys.stderr)
    return 0


def _ros_type(dds_type: str) -> str:
    """``geometry_msgs::msg::dds_::PoseStamped_`` → ``geometry_msgs/msg/PoseStamped``."""
    parts = dds_type.split("::")
    if len(parts) == 4 and parts[2] == "dds_":
        return f"{parts[0]}/{parts[1]}/{parts[3].rstrip('_')}"
    return dds_type
