"""The IoT device node: owns the devices' buffers (D0 each at a mission's start) and delivers granted data.

On a mission's device positions (stamped with its first slot ``t0``) it refills every buffer and publishes
them for ``t0``; on a grant for slot ``t`` it delivers ``Q·Δt = min(R·Δt, D)`` from the granted device
(eq. 8, :func:`uav_morl.sim.scheduler.delivered`), then publishes what each device delivered in ``t`` and the
buffers for ``t + 1``. Device positions and grants whose slot lies outside the mission's window are refused
(:mod:`uav_morl.nodes.window`).
"""

import math

import numpy as np

from msg_adapters import conversions as cv
from msg_adapters import topics as tp
from msg_adapters.quoting import quote
from uav_morl.nodes.node import Node
from uav_morl.nodes.params import DeviceParams
from uav_morl.nodes.window import MissionWindow
from uav_morl.scenario import Scenario
from uav_morl.sim.devices import DeviceBuffers
from uav_morl.sim.scheduler import delivered


class Devices(Node):
    name = "device_node"
    publishes = (tp.DEVICE_BUFFERS, tp.DEVICE_COLLECTED, tp.STATUS)
    subscribes = (tp.DEVICE_POSITIONS, tp.GRANT)

    def __init__(self, params: DeviceParams):
        self.p = params
        self.scenario = Scenario.load(params.scenario_path)
        self.buffers: DeviceBuffers | None = None
        self.next_slot: int | None = None       # the slot whose grant is expected
        self.window = MissionWindow(self.scenario.max_steps)
        self.counters = {"grants": 0, "delivered": 0.0, "stale_grants": 0, "missed_grants": 0, "malformed": 0,
                         "implausible_slots": 0}
        delivered(1.0, 1.0, 1.0)           # load the compiled function now, not in the first slot

    def subscriptions(self):
        return {tp.DEVICE_POSITIONS: self.on_positions, tp.GRANT: self.on_grant}

    def start(self, bus):
        super().start(bus)
        self.publish_status("ready")

    def on_positions(self, msg):
        try:
            positions = cv.parse_device_poses(msg)
            if len(positions) != self.scenario.num_devices:
                raise cv.MalformedMessage(f"device positions: {len(positions):,} devices, the scenario has "
                                          f"{self.scenario.num_devices}")
        except cv.MalformedMessage as err:
            self.refuse(tp.DEVICE_POSITIONS, "malformed", str(err))
            raise
        t0 = self.window.new_mission(cv.slot_of(msg.header, self.scenario.slot), self.refuse)
        if t0 is None:
            return                                    # a copy of the mission in progress, an older one, or refused
        self.window.open(t0)
        self.buffers = DeviceBuffers(np.full(len(positions), self.scenario.initial_data))
        self.next_slot = t0
        self.bus.publish(tp.DEVICE_BUFFERS, cv.device_array(self.buffers.remaining, t0))
        self.publish_status(f"{len(positions)} buffers filled for the mission starting at slot {t0}")

    def on_grant(self, msg):
        try:
            fields = cv.parse_json(msg, ("slot", "device", "rate"), "grant")
            slot, device = cv.parse_int(fields, "slot", "grant"), cv.parse_int(fields, "device", "grant")
            rate = fields["rate"]
            if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not math.isfinite(rate) or rate < 0:
                raise cv.MalformedMessage(f"grant: 'rate' must be a finite number ≥ 0, got {quote(rate)}")
            if self.buffers is not None and not -1 <= device < len(self.buffers.remaining):
                raise cv.MalformedMessage(f"grant: device {device} out of range -1..{len(self.buffers.remaining) - 1}")
        except (cv.MalformedMessage, TypeError, ValueError) as err:
            self.refuse(tp.GRANT, "malformed", str(err))
            raise cv.MalformedMessage(str(err)) from None
        if self.buffers is None or slot < self.next_slot:
            self.counters["stale_grants"] += 1
            return
        if not self.window.holds(slot):                # adopting it would make every later grant stale
            self.refuse(tp.GRANT, "implausible_slots", f"a grant of {self.window.describe(slot)}")
            return
        if slot > self.next_slot:                      # a grant went missing: serve this one, count the gap
            self.counters["missed_grants"] += slot - self.next_slot
        collected = np.zeros(len(self.buffers.remaining))
        if device >= 0:
            amount = delivered(rate, self.buffers.remaining[device], self.scenario.slot)
            collected[device] = self.buffers.deliver(device, amount)
            self.counters["grants"] += 1
            self.counters["delivered"] += float(collected[device])
        self.next_slot = slot + 1
        self.bus.publish(tp.DEVICE_COLLECTED, cv.device_array(collected, slot))
        self.bus.publish(tp.DEVICE_BUFFERS, cv.device_array(self.buffers.remaining, slot + 1))

    def status_values(self):
        values = dict(self.counters)
        if self.buffers is not None:
            values["remaining"] = [float(v) for v in self.buffers.remaining]
        return values
