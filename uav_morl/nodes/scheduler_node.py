"""The scheduler node: grants each slot to one device (eq. 7) and states its rate.

For slot ``t`` it pairs the SNRs of ``t`` with the buffers of ``t`` and grants the device with the highest
SNR ≥ Σ among those with data left (:func:`uav_morl.sim.scheduler.grant`), with its Shannon rate
(:func:`uav_morl.sim.channel.rate`); ``device = −1`` when nobody qualifies.
"""

import numpy as np

from msg_adapters import conversions as cv
from msg_adapters import topics as tp
from uav_morl.nodes.node import Node
from uav_morl.nodes.params import SchedulerParams
from uav_morl.scenario import Scenario
from uav_morl.sim.channel import ChannelParams, rate
from uav_morl.sim.scheduler import grant


class Scheduler(Node):
    name = "scheduler_node"
    publishes = (tp.GRANT, tp.STATUS)
    subscribes = (tp.CHANNEL_SNR, tp.DEVICE_BUFFERS)

    def __init__(self, params: SchedulerParams):
        self.p = params
        self.scenario = Scenario.load(params.scenario_path)
        self.channel = ChannelParams.from_scenario(self.scenario)
        self.snr: dict[int, object] = {}
        self.buffers: dict[int, object] = {}
        self.last_granted_slot = -1
        self.counters = {"slots": 0, "granted": 0, "malformed": 0}
        # load the compiled functions now, not in the first slot
        grant(np.zeros(1), np.ones(1), 0.0), rate(20.0, self.channel)

    def subscriptions(self):
        return {tp.CHANNEL_SNR: self.on_snr, tp.DEVICE_BUFFERS: self.on_buffers}

    def start(self, bus):
        super().start(bus)
        self.publish_status("ready")

    def on_snr(self, msg):
        self._store(self.snr, msg, "SNR")

    def on_buffers(self, msg):
        self._store(self.buffers, msg, "buffers", non_negative=True)

    def _store(self, table, msg, what, non_negative=False):
        try:
            slot, values = cv.parse_device_array(msg, non_negative=non_negative)
        except cv.MalformedMessage as err:
            self.counters["malformed"] += 1
            self.bus.log("warn", f"refused {what}: {err}")
            raise
        if slot <= self.last_granted_slot:
            return
        table[slot] = values
        if slot in self.snr and slot in self.buffers:
            self.decide(slot)

    def decide(self, slot):
        snr, remaining = self.snr.pop(slot), self.buffers.pop(slot)
        if len(snr) != len(remaining):
            self.counters["malformed"] += 1
            self.bus.log("warn", f"slot {slot}: {len(snr)} SNRs but {len(remaining)} buffers; no grant")
            return
        k = int(grant(snr, remaining, self.scenario.snr_threshold_db))
        r = float(rate(snr[k], self.channel)) if k >= 0 else 0.0
        self.last_granted_slot = slot
        for table in (self.snr, self.buffers):            # anything older can no longer be paired
            for old in [s for s in table if s <= slot]:
                del table[old]
        self.counters["slots"] += 1
        self.counters["granted"] += k >= 0
        self.bus.publish(tp.GRANT, cv.json_message(slot=slot, device=k, rate=r,
                                                   snr_db=float(snr[k]) if k >= 0 else None))

    def status_values(self):
        return dict(self.counters)
