"""The live Rerun view of a running graph (``uav-morl launch --rerun``): what ``uav-morl replay`` shows for a bag,
as the missions fly — into a spawned viewer, or into an ``.rrd`` file (``save``)."""

from msg_adapters import topics as tp
from uav_morl.nodes.node import Node
from uav_morl.nodes.params import RerunParams
from uav_morl.scenario import Scenario


class RerunView(Node):
    name = "rerun_node"
    publishes = (tp.STATUS,)
    subscribes = (tp.DEVICE_POSITIONS, tp.TRANSITION, tp.PREFERENCE)
    lossless = True

    def __init__(self, params: RerunParams):
        from uav_morl.rerun.recording import RerunLogger, open_stream
        self.p = params
        self.rec = open_stream("live", save=params.save or None, spawn=not params.save)
        self.logger = RerunLogger(self.rec, Scenario.load(params.scenario_path))

    def subscriptions(self):
        # a malformed record raises MalformedMessage: counted and logged by Node.deliver, and the view goes on
        return {tp.DEVICE_POSITIONS: self.logger.positions, tp.TRANSITION: self.logger.transition,
                tp.PREFERENCE: self.logger.preference_message}

    def start(self, bus):
        super().start(bus)
        # announced as the recorder is: a simulator that waits for this node starts once it listens (it had
        # waited its whole startup_timeout, 30 s, then flown without it)
        self.publish_status(f"viewing into {self.p.save}" if self.p.save else "viewing in a spawned viewer")
