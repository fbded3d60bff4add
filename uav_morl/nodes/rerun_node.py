"""The live Rerun view of a running graph (``uav-morl launch --rerun``): what ``uav-morl replay`` shows for a bag,
as the missions fly — into a spawned viewer, or into an ``.rrd`` file (``save``)."""

from msg_adapters import topics as tp
from msg_adapters.conversions import MalformedMessage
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
        return {tp.DEVICE_POSITIONS: self._refusing(tp.DEVICE_POSITIONS, self.logger.positions),
                tp.TRANSITION: self._refusing(tp.TRANSITION, self.logger.transition),
                tp.PREFERENCE: self.logger.preference_message}

    def _refusing(self, topic, handler):
        def handle(msg):
            try:
                handler(msg)
            except MalformedMessage as err:          # counted and logged, and the view goes on
                self.refuse(topic, "malformed", str(err))
                raise
        return handle

    def start(self, bus):
        super().start(bus)
        self.publish_status("viewing" + (f" into {self.p.save}" if self.p.save else " in a Rerun viewer"))

    def status_values(self):
        return dict(self.logger.counts)

    def close(self):
        self.rec.flush()
        if self.p.save:
            self.rec.disconnect()
