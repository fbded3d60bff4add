"""The recorder node: every topic of the graph (or those chosen) into one rosbag2-compatible MCAP file.

It announces itself on ``/mission/status`` like the other nodes, so a simulator that lists ``recorder_node`` in
``wait_for`` starts only once the recorder listens (``uav-morl launch --record`` does that). Messages are logged
at the time their writer stamped them (DDS source timestamp; where a runtime does not give it, the time they are
taken). Over DDS the recorder takes what has gathered every ``batch_ms`` (not under rclpy, whose executor calls
back per message), so the file is in take order, topic by topic within a batch; readers that want log-time order
use the index (``mcap``'s reader does). SIGINT/SIGTERM close the file properly (summary, statistics, footer);
after a SIGKILL the file is readable up to its last complete chunk (:mod:`uav_morl.bags.writer`).
"""

import time

from uav_morl.bags.writer import BagWriter
from msg_adapters import topics as tp
from uav_morl.nodes.node import Node
from uav_morl.nodes.params import RecorderParams


class Recorder(Node):
    name = "recorder_node"
    publishes = (tp.STATUS,)
    subscribes = tuple(tp.TOPICS)
    lossless = True
    raw = True                                   # the bytes off the wire go into the bag as they are

    def __init__(self, params: RecorderParams, clock=time.time_ns):
        self.p = params
        self.topics = list(params.topics) or list(tp.TOPICS)
        self.subscribes = tuple(self.topics)
        self.clock = clock
        self.batch_seconds = params.batch_ms / 1000.0
        self.writer = BagWriter(params.path, chunk_size=params.chunk_size, compression=params.compression)
        for topic in self.topics:                # channels up front: a bag lists them even if a topic stays silent
            self.writer.channel(topic)

    def subscriptions(self):
        return {topic: self._recorder(topic) for topic in self.topics}

    def _recorder(self, topic):
        msg_type = tp.TOPICS[topic].type

        def record(cdr: bytes, sent_ns: int | None = None):
            if not self.writer.closed:
                self.writer.write_raw(topic, cdr, sent_ns or self.clock(), msg_type)
        return record

    def start(self, bus):
        super().start(bus)
        self.publish_status(f"recording to {self.p.path}")

    def status_values(self):
        return {"path": self.p.path, "messages": self.writer.messages}

    def close(self):
        self.writer.close()
