"""The scheduler node: grants each slot to one device (eq. 7) and states its rate.

For slot ``t`` it pairs the SNRs of ``t`` with the buffers of ``t`` and grants the device with the highest
SNR ≥ Σ among those with data left (:func:`uav_morl.sim.scheduler.grant`), with its Shannon rate
(:func:`uav_morl.sim.channel.rate`); ``device = −1`` when nobody qualifies. It reads the mission's device positions
only for their stamp: a slot outside the mission's window is refused (:mod:`uav_morl.nodes.window`).
"""

import numpy as np

from msg_adapters import conversions as cv
from msg_adapters import topics as tp
from uav_morl.nodes.node import Node
from uav_morl.nodes.params import SchedulerParams
from uav_morl.nodes.window import MissionWindow
from uav_morl.scenario import Scenario
from uav_morl.sim.channel import ChannelParams, rate
from uav_morl.sim.scheduler import grant


class Scheduler(Node):
    name = "scheduler_node"
    publishes = (tp.GRANT, tp.STATUS)
    subscribes = (tp.CHANNEL_SNR, tp.DEVICE_BUFFERS, tp.DEVICE_POSITIONS)

    def __init__(self, params: SchedulerParams):
        self.p = params
        self.scenario = Scenario.load(params.scenario_path)
        self.channel = ChannelParams.from_scenario(self.scenario)
        self.snr: dict[int, object] = {}
        self.buffers: dict[int, object] = {}
        self.last_granted_slot = -1
        self.window = MissionWindow(self.scenario.max_steps)
        self.counters = {"slots": 0, "granted": 0, "malformed": 0, "implausible_slots": 0}
        # load the compiled functions now, not in the first slot
        grant(np.zeros(1), np.ones(1), 0.0), rate(20.0, self.channel)

    def subscriptions(self):
        return {tp.CHANNEL_SNR: self.on_snr, tp.DEVICE_BUFFERS: self.on_buffers, tp.DEVICE_POSITIONS: self.on_positions}

    def start(self, bus):
        super().start(bus)
        self.publish_status("ready")

    def on_positions(self, msg):
        """A new mission's window; the tables and the last granted slot are brought inside it (a pair stamped far
        ahead before the first positions arrived is dropped here)."""
        try:
            cv.parse_device_poses(msg)
        except cv.MalformedMessage as err:
            self.refuse(tp.DEVICE_POSITIONS, "malformed", str(err))
            raise
        t0 = self.window.new_mission(cv.slot_of(msg.header, self.scenario.slot), self.refuse)
        if t0 is None:
            return                                    # a copy of the mission in progress, an older one, or refused
        self.window.open(t0)
        self.last_granted_slot = min(self.last_granted_slot, t0 - 1)
        for table in (self.snr, self.buffers):
            for old in [s for s in table if not self.window.holds(s)]:
                del table[old]
        if t0 in self.snr and t0 in self.buffers:
            self.decide(t0)

    def on_snr(self, msg):
        self._store(self.snr, msg, "SNR")

    def on_buffers(self, msg):
        self._store(self.buffers, msg, "buffers", non_negative=True)

    def _store(self, table, msg, what, non_negative=False):
        try:
            slot, values = cv.parse_device_array(msg, non_negative=non_negative)
        except cv.MalformedMessage as err:
            self.refuse(tp.CHANNEL_SNR if table is self.snr else tp.DEVICE_BUFFERS, "malformed", f"{what}: {err}")
            raise
        if not self.window.holds(slot):
            self.refuse(tp.CHANNEL_SNR if table is self.snr else tp.DEVICE_BUFFERS, "implausible_slots",
                        f"{what} of {self.window.describe(slot)}")
            return
        if slot <= self.last_granted_slot:
            return
        if len(table) >= 4 * (self.scenario.max_steps + 2):     # never paired: keep the table bounded
            del table[min(table)]
        table[slot] = values
        if slot in self.snr and slot in self.buffers:
            self.decide(slot)

    def decide(self, slot):
        snr, remaining = self.snr.pop(slot), self.buffers.pop(slot)
        if len(snr) != len(remaining):
            self.refuse(tp.CHANNEL_SNR, "malformed", f"slot {slot}: {len(snr)} SNRs but {len(remaining)} buffers; "
                                                     f"no grant")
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
