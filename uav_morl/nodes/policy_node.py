"""The policy server: holds the MOSAC actor (or the Naive rule) and commands the UAV slot by slot.

For slot ``t`` it needs the pose, the battery and the SNRs of ``t``, the mission's device positions and what the
devices hold. As the paper assumes, it does not read the buffers: it *infers* them from what was collected
(``D^k = D0 − Σ collected``, subtracted slot by slot in the simulator's order, so the observation is the
training simulator's bit for bit). A policy node that joins a mission late (restarted) takes the buffers once
from ``/devices/buffers`` and infers from there on; so does one that misses a collection report.

It acts on the latest *valid* preference from ``/preference`` or from its ``preference`` parameter (set while it
runs through ROS 2's parameter service); a malformed one (NaN, negative, wrong length, zero sum) is refused with a
logged reason, counted on ``/mission/status``, and the previous one stays in force. With ``mission_preferences``
each mission starts with its own preference, applied when the mission's device positions arrive (before its first
decision), so no message needs to arrive between missions.
Each command carries the preference it was decided with and the decision latency: from the arrival of the last
input the decision needed (the runtime's ``arrived_ns``, queueing in the reader included) to the command's
publication. A slot outside the mission's window is refused (:mod:`uav_morl.nodes.window`), as are poses off the
area and batteries outside [0, b0].

The policy is a checkpoint (``.pt``, served with torch) or its ONNX export (``.onnx``, ``uav-morl export --onnx``,
served with onnxruntime: the process then never imports torch); the file's extension chooses.
"""

import time

import numpy as np

from msg_adapters import conversions as cv
from msg_adapters import topics as tp
from msg_adapters.quoting import quote
from uav_morl.nodes.node import Node, Refused
from uav_morl.nodes.params import PolicyParams
from uav_morl.nodes.window import MissionWindow
from uav_morl.scenario import Scenario
from uav_morl.sim.observation import observation_size, observe_into
from uav_morl.sim.uav import NUM_ACTIONS, action_mask_into, battery_to_destination


def load_policy(params: PolicyParams, scenario: Scenario):
    """``act(obs, mask, preference) -> action`` and a per-mission ``reset()``, from the node's parameters."""
    if params.policy == "naive":
        from uav_morl.references.naive import NaivePolicy
        rule = NaivePolicy.for_scenario(scenario, params.naive_devices)
        return (lambda obs, mask, preference: rule.act(obs, mask)), rule.reset, f"Naive (N = {params.naive_devices})"
    path = params.path(params.policy)
    if path.suffix == ".onnx":                     # an export (uav-morl export --onnx): onnxruntime, no torch
        from uav_morl.learn.onnx_policy import OnnxPolicy
        policy, backend = OnnxPolicy.load(path, scenario, greedy=params.greedy, seed=params.seed,
                                          homing=params.homing), "onnxruntime"
    else:
        from uav_morl.learn.policy import MosacPolicy
        policy, backend = MosacPolicy.load(path, scenario, greedy=params.greedy, seed=params.seed,
                                           homing=params.homing), "torch"
    homing = ", homing" if params.homing else ""
    return policy.act, (lambda: None), f"{policy.meta.get('algorithm', 'MOSAC')} ({path.name}, {backend}{homing})"


class PolicyServer(Node):
    name = "policy_node"
    publishes = (tp.UAV_CMD, tp.STATUS)
    subscribes = (tp.UAV_POSE, tp.UAV_BATTERY, tp.CHANNEL_SNR, tp.DEVICE_POSITIONS, tp.DEVICE_COLLECTED,
                  tp.DEVICE_BUFFERS, tp.PREFERENCE)

    def __init__(self, params: PolicyParams, act=None, reset=None, label: str | None = None):
        self.p = params
        self.scenario = Scenario.load(params.scenario_path)
        if act is None:
            act, reset, label = load_policy(params, self.scenario)
        self.act, self.reset_policy, self.label = act, reset or (lambda: None), label or "policy"
        self.preference = cv.parse_preference(cv.preference_message(params.preference))
        self.preference_source = "parameter"
        self.mission_start: int | None = None
        self.missions_served = 0
        self.device_xy: np.ndarray | None = None
        self.remaining: np.ndarray | None = None
        self.known_through = -1                    # remaining[] accounts for collections of slots < this
        self.pending_collected: dict[int, np.ndarray] = {}
        self.buffers: dict[int, np.ndarray] = {}
        self.pose: dict[int, tuple[float, float]] = {}
        self.battery: dict[int, float] = {}
        self.snr: dict[int, np.ndarray] = {}
        self.decided = -1
        self.synced = False
        self.obs = np.zeros(observation_size(self.scenario.num_devices), np.float32)
        self.mask = np.zeros(NUM_ACTIONS, np.uint8)
        self.latencies_ms: list[float] = []
        self.window = MissionWindow(self.scenario.max_steps)
        self.counters = {"decisions": 0, "preferences_accepted": 0, "preferences_refused": 0, "malformed": 0,
                         "implausible_slots": 0, "resynchronised": 0, "missed_collections": 0}
        self.last_refusal = ""
        self._warm_up()

    def _warm_up(self):
        """One decision on a dummy observation: compiled functions and torch load now, not in slot 0."""
        s = self.scenario
        k = s.num_devices
        observe_into(self.obs, 0.0, 0.0, s.battery_capacity, 0.0, np.full(k, s.initial_data), np.zeros((k, 2)),
                     np.zeros(k), s.altitude, 0.0, 0.0, s.battery_capacity, s.initial_data,
                     s.length_scale, s.snr_threshold_db)
        action_mask_into(self.mask, *s.start_index, s.battery_capacity, *s.destination_index, *s.lattice_shape,
                         s.move_cost, s.hover_cost)
        battery_to_destination(0, 0, 1, 1, s.move_cost)
        self.act(self.obs, self.mask, self.preference.astype(np.float32))
        self.reset_policy()
        self.obs[:] = 0.0

    def subscriptions(self):
        return {tp.UAV_POSE: self.on_pose, tp.UAV_BATTERY: self.on_battery, tp.CHANNEL_SNR: self.on_snr,
                tp.DEVICE_POSITIONS: self.on_positions, tp.DEVICE_COLLECTED: self.on_collected,
                tp.DEVICE_BUFFERS: self.on_buffers, tp.PREFERENCE: self.on_preference}

    def start(self, bus):
        super().start(bus)
        self.bus.log("info", f"serving {self.label}, preference {self.preference.round(3).tolist()}")
        self.publish_status("ready")

    # --- preference ---------------------------------------------------------------------------------------
    def on_preference(self, msg):
        self.apply_preference(msg, "/preference")

    def set_parameter(self, name, value):
        """``preference`` set through the parameter service (``ros2 param set /policy_node preference "[0.8,
        0.2]"``): validated, counted and logged exactly as a message on /preference."""
        if name != "preference":
            super().set_parameter(name, value)
        if not isinstance(value, (list, tuple)) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            self._refuse(cv.MalformedMessage(f"preference must be a list of numbers [w_data, w_energy], got "
                                             f"{quote(value)}"))
        self.apply_preference(cv.preference_message(value), "parameter")

    def apply_preference(self, msg, source: str):
        try:
            w = cv.parse_preference(msg)
        except cv.MalformedMessage as err:
            self._refuse(err)
        self.preference = w
        self.preference_source = source
        self.counters["preferences_accepted"] += 1
        self.bus.log("info", f"preference now {w.round(3).tolist()}")
        self.publish_status(f"preference {w.round(3).tolist()}")

    def _refuse(self, err: cv.MalformedMessage):
        """Count, log (rate-limited) and re-raise a refused preference; the one in force stays."""
        self.last_refusal = str(err)
        self.refuse(tp.PREFERENCE, "preferences_refused", f"{err}; keeping {self.preference.round(3).tolist()}",
                    kind=err.kind, what="a preference")
        raise Refused(str(err), err.kind) from None

    # --- the mission's state ------------------------------------------------------------------------------
    def on_positions(self, msg):
        t0 = self.window.new_mission(cv.slot_of(msg.header, self.scenario.slot), self.refuse)
        if t0 is None:
            return                                    # a copy of the mission in progress, an older one, or refused
        xy = cv.parse_device_poses(msg, self.scenario.num_devices)
        self.window.open(t0)
        self.device_xy = xy
        self.mission_start = t0
        if self.p.mission_preferences:                 # the preference this mission starts with, set before it flies
            pairs = self.p.mission_preferences
            i = min(2 * self.missions_served, len(pairs) - 2)
            self.apply_preference(cv.preference_message(pairs[i:i + 2]), "mission_preferences")
        self.missions_served += 1
        self.remaining = np.full(len(self.device_xy), self.scenario.initial_data)
        self.known_through = t0
        self.synced = False                        # until the first decision shows whether history is missing
        self.reset_policy()
        for table in (self.pose, self.battery, self.snr, self.pending_collected, self.buffers):
            for old in [s for s in table if not self.window.holds(s)]:
                del table[old]
        self._try_decide()

    def on_collected(self, msg):
        slot, values = cv.parse_device_array(msg, self.scenario.num_devices, non_negative=True)
        if self._plausible(tp.DEVICE_COLLECTED, slot):
            self.pending_collected[slot] = values
            self._try_decide()

    def on_buffers(self, msg):
        slot, values = cv.parse_device_array(msg, self.scenario.num_devices, non_negative=True)
        if self._plausible(tp.DEVICE_BUFFERS, slot):
            self.buffers[slot] = values
            for old in [s for s in self.buffers if s < slot - 20]:
                del self.buffers[old]
            self._try_decide()

    def on_pose(self, msg):
        s, p = self.scenario, msg.pose.position
        x, y, slot = p.x, p.y, cv.slot_of(msg.header, self.scenario.slot)
        if not (-s.step_length <= x <= s.area_x + s.step_length and -s.step_length <= y <= s.area_y + s.step_length):
            raise cv.MalformedMessage(f"a pose at ({quote(x)}, {quote(y)}) m, off the area")
        if self._plausible(tp.UAV_POSE, slot):
            self.pose[slot] = (x, y)
            self._try_decide()

    def on_battery(self, msg):
        charge, slot = float(msg.charge), cv.slot_of(msg.header, self.scenario.slot)
        if not 0.0 <= charge <= self.scenario.battery_capacity:
            raise cv.MalformedMessage(f"a charge of {quote(charge)} outside [0, {self.scenario.battery_capacity:g}]")
        if self._plausible(tp.UAV_BATTERY, slot):
            self.battery[slot] = charge
            self._try_decide()

    def on_snr(self, msg):
        slot, values = cv.parse_device_array(msg, self.scenario.num_devices)
        if self._plausible(tp.CHANNEL_SNR, slot):
            self.snr[slot] = values
            self._try_decide()

    def _plausible(self, topic: str, slot: int) -> bool:
        """Inside the mission's window; before the first mission is known, kept in tables of bounded size."""
        if not self.window.holds(slot):
            self.refuse(topic, "implausible_slots", self.window.describe(slot))
            return False
        if self.window.start is None:
            for table in (self.pose, self.battery, self.snr, self.pending_collected, self.buffers):
                if len(table) > 4 * (self.scenario.max_steps + 2):
                    del table[min(table)]
        return True

    # --- deciding -----------------------------------------------------------------------------------------
    def _buffers_known_at(self, t: int) -> bool:
        """Bring ``remaining`` to slot ``t`` (collections of slots < t); False while something is still missing."""
        if not self.synced:
            if t == self.mission_start:
                self.synced = True                 # there from the mission's start: infer all the way
            elif t in self.buffers:                # joined late: take the devices' account once
                self.remaining = self.buffers[t].copy()
                self.known_through = t
                self.synced = True
                self.counters["resynchronised"] += 1
                self.bus.log("info", f"joined the mission at slot {t}: buffers taken from {tp.DEVICE_BUFFERS}")
                self.publish_status(f"joined the mission at slot {t}")
            else:
                return False
        while self.known_through < t:
            c = self.pending_collected.pop(self.known_through, None)
            if c is None:
                return self._collection_missed(t)
            self.remaining -= c                    # slot by slot, as the simulator subtracts
            self.known_through += 1
        return True

    def _collection_missed(self, t: int) -> bool:
        """A collection report that never came (its writer not yet matched when it was sent, say) would stall the
        inference for the rest of the mission. The devices publish it before their buffers of the next slot, so
        with ``/devices/buffers`` of ``t`` here and a collection still missing, take the devices' account: the
        same numbers the inference would give (each buffer less what it delivered, in the same order)."""
        if t not in self.buffers:
            return False
        self.counters["missed_collections"] += 1
        self.bus.log("warn", f"slot {t}: no collection report for slot {self.known_through}; buffers taken from "
                             f"{tp.DEVICE_BUFFERS}")
        self.remaining = self.buffers[t].copy()
        self.known_through = t
        for old in [s for s in self.pending_collected if s < t]:
            del self.pending_collected[old]
        return True

    def _try_decide(self):
        if self.mission_start is None:
            return
        ready = [t for t in self.pose if t in self.battery and t in self.snr and t > self.decided
                 and t >= self.mission_start]
        if ready:
            t = max(ready)
            entered = time.time_ns()
            if self._buffers_known_at(t):
                self._decide(t, self.arrived_ns if self.arrived_ns is not None else entered)

    def _decide(self, t, arrived):
        s = self.scenario
        x, y = self.pose[t]
        i, j = int(round(x / s.step_length)), int(round(y / s.step_length))
        battery = self.battery[t]
        fi, fj = s.destination_index
        b_sc = battery_to_destination(i, j, fi, fj, s.move_cost)
        observe_into(self.obs, i * s.step_length, j * s.step_length, battery, b_sc, self.remaining,
                     self.device_xy, self.snr[t], s.altitude, fi * s.step_length, fj * s.step_length,
                     s.battery_capacity, s.initial_data, s.length_scale, s.snr_threshold_db)
        action_mask_into(self.mask, i, j, battery, fi, fj, *s.lattice_shape, s.move_cost, s.hover_cost)
        action = int(self.act(self.obs, self.mask, self.preference.astype(np.float32)))
        # from the arrival of the input that completed the slot (it is being handled now), queueing included; a
        # runtime that does not say when a message arrived leaves the time this handler began deciding
        latency = max(time.time_ns() - arrived, 0) / 1e6
        self.bus.publish(tp.UAV_CMD, cv.json_message(slot=t, action=action,
                                                     preference=[float(v) for v in self.preference],
                                                     latency_ms=latency))
        self.latencies_ms.append(latency)
        self.latencies_ms = self.latencies_ms[-10_000:]
        self.decided = t
        self.counters["decisions"] += 1
        if self.counters["decisions"] % 25 == 0:
            self.publish_status("serving")
        for table in (self.pose, self.battery, self.snr):
            for old in [s for s in table if s <= t]:
                del table[old]

    def status_values(self):
        values = {"policy": self.label, "preference": [float(v) for v in self.preference],
                  "preference_source": self.preference_source, **self.counters}
        if self.last_refusal:
            values["last_refusal"] = self.last_refusal
        if self.latencies_ms:
            lat = np.array(self.latencies_ms)
            values.update(latency_p50_ms=float(np.percentile(lat, 50)), latency_p99_ms=float(np.percentile(lat, 99)))
        return values
