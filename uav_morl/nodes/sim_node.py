"""The world/channel simulator node: owns the city, the UAV and the channel; drives the slots.

A slot ``t`` of a mission (DESIGN.md §6): the node publishes the UAV's pose and battery and every device's SNR
for ``t``; the scheduler grants the slot, the device node delivers and publishes what was collected, the policy
publishes a command for ``t``; with both (lockstep) or at the slot's deadline (real time), the node applies the
command exactly as the training simulator does (:func:`uav_morl.sim.transition.advance`: a masked or missing
command means hover, or the safety controller's move when hovering is infeasible), publishes its account of the
slot on ``/mission/transition`` and moves on to ``t + 1``. With the same seed and a deterministic policy it
reproduces ``HarvestEnv`` step for step (tested).

Missions follow one another (``missions``); the slot after a mission's last is left empty, so no message of
the old mission carries a slot of the new one.
"""

import numpy as np
from gymnasium.utils import seeding

from msg_adapters import conversions as cv
from msg_adapters.builtin_interfaces import Duration
from msg_adapters.diagnostic_msgs import DiagnosticStatus
from msg_adapters.encoded import PathEncoder
from msg_adapters.geometry_msgs import Point, Pose, Vector3
from msg_adapters.std_msgs import ColorRGBA
from msg_adapters.transition import encoded_transition
from msg_adapters.visualization_msgs import Marker, MarkerArray
from msg_adapters import topics as tp
from uav_morl.nodes.node import Node, status_dict
from uav_morl.nodes.params import SimParams
from uav_morl.scenario import Scenario
from uav_morl.sim.city import CELL
from uav_morl.sim.transition import BatchState, channel_into
from uav_morl.sim.uav import ACTIONS, DX, DY, HOVER, NUM_ACTIONS, action_cost, action_mask_into, toward_destination
from uav_morl.sim.world import world_for

WAITING, FLYING, PAUSED, DONE = "waiting for nodes", "flying", "between missions", "done"
PATH_EVERY = 10


class Simulator(Node):
    name = "sim_node"
    publishes = (tp.UAV_POSE, tp.UAV_BATTERY, tp.UAV_PATH, tp.CHANNEL_SNR, tp.DEVICE_POSITIONS, tp.STATUS,
                 tp.TRANSITION, tp.MARKERS)
    subscribes = (tp.UAV_CMD, tp.DEVICE_COLLECTED, tp.STATUS)

    def __init__(self, params: SimParams):
        self.p = params
        self.scenario = Scenario.load(params.scenario_path)
        self.world = world_for(self.scenario)
        s = self.scenario
        self.state = BatchState.empty(1, s.num_devices, s.max_steps)
        self.mask = np.zeros((1, NUM_ACTIONS), np.uint8)
        self.phase = WAITING
        self.heard: set[str] = set()
        self.started_at: float | None = None       # the runtime's time of the first tick
        self.settle_until: float | None = None
        self.slot = 0                  # the graph's slot counter (sim time / Δt), across missions
        self.mission = -1
        self.mission_start = 0
        self.command: dict | None = None
        self.collected: np.ndarray | None = None
        self.deadline = 0.0
        self.opened_at = 0.0
        self.open_at: float | None = None
        self.path: list = []
        self.path_encoder = PathEncoder()
        self.counters = {"slots": 0, "timeouts": 0, "refused": 0, "stale_commands": 0, "malformed": 0,
                         "missing_collections": 0}
        self.totals = np.zeros(3)      # data, battery used, slots of the mission
        self.results: list[dict] = []
        # compiled functions load on their first call (tens of ms each): not in the middle of slot 0
        warm = BatchState.empty(1, s.num_devices, s.max_steps)
        warm.position[0] = s.start_index
        channel_into(0, warm.position, warm.step, warm.device_cell, warm.device_xy, warm.shadowing, warm.snr_db,
                     warm.los, self.world.los, self.world.physics)
        action_mask_into(self.mask[0], *s.start_index, s.battery_capacity, *s.destination_index, *s.lattice_shape,
                         s.move_cost, s.hover_cost)

    def subscriptions(self):
        return {tp.UAV_CMD: self.on_command, tp.DEVICE_COLLECTED: self.on_collected, tp.STATUS: self.on_status}

    def start(self, bus):
        super().start(bus)
        self.publish_markers()
        self.publish_status(WAITING)

    # --- inputs -------------------------------------------------------------------------------------------
    def on_status(self, msg):
        for name in status_dict(msg):
            name = name.removeprefix("uav_morl/")
            if name in self.p.wait_for:              # only the peers waited for: the set cannot grow with input
                self.heard.add(name)

    def on_command(self, msg):
        fields = cv.parse_json(msg, ("slot", "action"), "command")
        slot, action = cv.parse_int(fields, "slot", "command"), cv.parse_int(fields, "action", "command")
        if self.phase != FLYING or slot != self.slot or self.command is not None:
            self.counters["stale_commands"] += 1
            return
        preference = fields.get("preference")
        try:
            preference = [float(v) for v in cv.parse_preference(cv.preference_message(preference))]
        except (TypeError, ValueError):
            preference = None                       # informative only: an unreadable one is not recorded
        self.command = {**fields, "action": action, "preference": preference}

    def on_collected(self, msg):
        slot, values = cv.parse_device_array(msg, self.scenario.num_devices, non_negative=True)
        if self.phase == FLYING and slot == self.slot and self.collected is None:
            self.collected = values

    # --- the slot loop ------------------------------------------------------------------------------------
    def tick(self, now):
        if self.phase == WAITING:
            if self.started_at is None:
                self.started_at = now
            if self.settle_until is None:
                missing = sorted(set(self.p.wait_for) - self.heard) + self.unmatched()
                if not missing or now - self.started_at > self.p.startup_timeout:
                    if missing:
                        self.bus.log("warn", f"starting without {', '.join(missing)}")
                    self.settle_until = now + self.p.settle
                return 0.05
            if now < self.settle_until:
                return self.settle_until - now
            self.begin_mission(now)
            return self.p.command_timeout
        if self.phase == DONE:
            return 1.0
        if self.phase == PAUSED:
            if now < self.resume_at:
                return self.resume_at - now
            self.begin_mission(now)
            return self.p.command_timeout
        if self.open_at is not None:       # paced lockstep: the next slot opens no sooner than 1/pace_hz
            if now < self.open_at:
                return self.open_at - now
            self.open_at = None
            self.open_slot(now)
            return self.p.command_timeout
        if self.p.mode == "lockstep":
            if (self.command is not None and self.collected is not None) or now >= self.deadline:
                self.advance(now)
            return max(self.deadline - now, 0.0) if self.open_at is None else max(self.open_at - now, 0.0)
        if now >= self.deadline:           # real time
            self.advance(now)
        return max(self.deadline - now, 0.0)

    def publish_path(self):
        """The mission's path so far, for viewers: every PATH_EVERY slots and at the end, and only when someone
        listens. The bytes grow by one pose a slot (:class:`~msg_adapters.encoded.PathEncoder`): serialising a
        150-pose Path anew costs ~6 ms in Python, which a recorder listening to it would take from every slot."""
        if self.path and self.wanted(tp.UAV_PATH):
            self.bus.publish(tp.UAV_PATH, self.path_encoder.encode(self.path))

    def wanted(self, topic: str) -> bool:
        matched = getattr(self.bus, "matched", None)
        return matched is None or matched(topic) > 0

    def unmatched(self) -> list[str]:
        """The per-slot topics whose readers are not all matched yet, and the per-slot inputs whose writers are not
        (when the runtime can tell): discovery matches each pair of endpoints on its own, so a peer's status heard
        and its readers matched do not mean its writers are (a loaded host has kept them apart for 50 s)."""
        missing = []
        matched = getattr(self.bus, "matched", None)
        if matched is not None:
            need = {tp.UAV_POSE: 0, tp.UAV_BATTERY: 0, tp.CHANNEL_SNR: 0}
            if "policy_node" in self.p.wait_for:
                need = {topic: n + 1 for topic, n in need.items()}
            if "scheduler_node" in self.p.wait_for:
                need[tp.CHANNEL_SNR] += 1
            missing += [f"readers of {t} ({matched(t)} of {n})" for t, n in need.items() if matched(t) < n]
        writers = getattr(self.bus, "writers_matched", None)
        if writers is not None:
            inputs = {tp.UAV_CMD: "policy_node", tp.DEVICE_COLLECTED: "device_node"}
            missing += [f"a writer of {t}" for t, peer in inputs.items()
                        if peer in self.p.wait_for and writers(t) < 1]
        return missing

    def begin_mission(self, now):
        s, st = self.scenario, self.state
        self.mission += 1
        seed = self.p.seed + (0 if self.p.repeat_seed else self.mission)
        rng, _ = seeding.np_random(seed)              # the generator HarvestEnv.reset(seed=seed) makes
        cells, shadowing = self.world.draw_episode(rng)
        st.position[0] = s.start_index
        st.battery[0] = s.battery_capacity
        st.remaining[0] = s.initial_data               # unused here: the device node owns the buffers
        st.step[0] = 0
        st.device_cell[0] = cells
        st.device_xy[0] = self.world.free_xy[cells]
        st.shadowing[0] = shadowing
        self.mission_start = self.slot
        self.mission_seed = seed
        self.totals[:] = 0.0
        self.path = []
        self.phase = FLYING
        self.bus.publish(tp.DEVICE_POSITIONS, cv.device_poses(st.device_xy[0], self.slot, s.slot))
        self.publish_markers()
        self.open_slot(now)
        self.publish_status(f"mission {self.mission} started (seed {seed})")

    def open_slot(self, now):
        """Draw the slot's channel and publish what the other nodes need for it."""
        s, st, t = self.scenario, self.state, self.slot
        channel_into(0, st.position, st.step, st.device_cell, st.device_xy, st.shadowing, st.snr_db, st.los,
                     self.world.los, self.world.physics)
        i, j = st.position[0]
        action_mask_into(self.mask[0], i, j, st.battery[0], *s.destination_index, *s.lattice_shape, s.move_cost,
                         s.hover_cost)
        x, y = i * s.step_length, j * s.step_length
        pose = cv.uav_pose(x, y, s.altitude, t, s.slot)
        self.path.append(pose)
        self.command, self.collected = None, None
        self.opened_at = now
        self.deadline = now + (self.p.command_timeout if self.p.mode == "lockstep" else 1.0 / self.p.rate_hz)
        self.bus.publish(tp.UAV_POSE, pose)
        self.bus.publish(tp.UAV_BATTERY, cv.battery_state(st.battery[0], s.battery_capacity, t, s.slot))
        self.bus.publish(tp.CHANNEL_SNR, cv.device_array(st.snr_db[0], t))
        if (t - self.mission_start) % PATH_EVERY == 0:
            self.publish_path()

    def advance(self, now):
        """Apply the slot's command (eq. 2–3) with its collection, exactly as ``transition.advance`` does."""
        s, st, ph = self.scenario, self.state, self.world.physics
        i, j = int(st.position[0, 0]), int(st.position[0, 1])
        timed_out = self.command is None
        asked = -1 if timed_out else int(self.command["action"])
        if timed_out:
            self.counters["timeouts"] += 1
            self.bus.log("warn", f"slot {self.slot}: no command within {self.p.command_timeout:g} s; hovering")
        refused = asked < 0 or asked >= NUM_ACTIONS or self.mask[0, asked] == 0
        a = asked
        if refused:
            a = HOVER if self.mask[0, HOVER] == 1 else toward_destination(i, j, ph.destination_i, ph.destination_j)
            if not timed_out:
                self.counters["refused"] += 1
                self.bus.log("warn", f"slot {self.slot}: refused action {asked} (masked); applying "
                                     f"{ACTIONS[a]}")
        if self.collected is None:
            self.counters["missing_collections"] += 1
            self.bus.log("warn", f"slot {self.slot}: no collection report within {self.p.command_timeout:g} s")
            collected_by_device = np.zeros(s.num_devices)
        else:
            collected_by_device = self.collected
        collected = float(collected_by_device.sum())
        energy = action_cost(a, ph.move_cost, ph.hover_cost)
        snr = [float(v) for v in st.snr_db[0]]
        battery_before = float(st.battery[0])
        st.position[0, 0] = i + DX[a]
        st.position[0, 1] = j + DY[a]
        st.battery[0] -= energy
        st.step[0] += 1
        arrived = bool(st.position[0, 0] == ph.destination_i and st.position[0, 1] == ph.destination_j)
        truncated = (not arrived) and int(st.step[0]) >= ph.max_steps
        reward = [collected / ph.total_data, -energy / ph.battery_capacity]
        self.totals += (collected, energy, 1.0)
        self.counters["slots"] += 1
        ended = arrived or truncated
        # the next slot's channel (drawn on arrival, as the training simulator does), also for the last slot
        channel_into(0, st.position, st.step, st.device_cell, st.device_xy, st.shadowing, st.snr_db, st.los,
                     self.world.los, self.world.physics)
        next_mask = np.zeros(NUM_ACTIONS, np.uint8)
        ni, nj = st.position[0]
        action_mask_into(next_mask, ni, nj, st.battery[0], *s.destination_index, *s.lattice_shape, s.move_cost,
                         s.hover_cost)
        self.bus.publish(tp.TRANSITION, encoded_transition(
            slot=self.slot, mission=self.mission, step=int(st.step[0]) - 1, asked=asked, action=int(a),
            refused=bool(refused), timed_out=timed_out, collected=collected,
            collected_by_device=[float(v) for v in collected_by_device], energy=energy, reward=reward,
            mask=[int(v) for v in self.mask[0]], next_mask=[int(v) for v in next_mask],
            position=[float(i * s.step_length), float(j * s.step_length)],
            next_position=[float(ni * s.step_length), float(nj * s.step_length)],
            battery=battery_before, snr=snr, next_snr=[float(v) for v in st.snr_db[0]],
            terminated=arrived, truncated=truncated,
            preference=self.command.get("preference") if self.command else None))
        self.slot += 1
        if not (self.slot - self.mission_start) % self.p.status_every:
            self.publish_status("flying")
        if ended:
            self.end_mission(now, arrived)
        elif self.p.mode == "lockstep" and self.p.pace_hz > 0:
            self.open_at = self.opened_at + 1.0 / self.p.pace_hz
        else:
            self.open_slot(now)

    def end_mission(self, now, arrived):
        s, st = self.scenario, self.state
        self.path.append(cv.uav_pose(st.position[0, 0] * s.step_length, st.position[0, 1] * s.step_length,
                                     s.altitude, self.slot, s.slot))
        self.publish_path()
        data, used, steps = self.totals
        s = self.scenario
        self.results.append({"mission": self.mission, "seed": self.mission_seed, "data": float(data),
                             "battery_used": float(used), "steps": int(steps), "arrived": arrived})
        self.publish_status(f"mission {self.mission} {'arrived' if arrived else 'truncated'}: "
                            f"{data:.0f} of {s.total_data:.0f} data units, {used:.1f} battery units, "
                            f"{int(steps)} slots")
        self.slot += 1                                # the empty slot between missions
        if self.p.missions and self.mission + 1 >= self.p.missions:
            self.phase = DONE
            self.finished = True
        elif self.p.mission_pause > 0:
            self.phase = PAUSED
            self.resume_at = now + self.p.mission_pause
        else:
            self.begin_mission(now)

    # --- diagnostics and viewers --------------------------------------------------------------------------
    def report(self):
        lines = [f"mission {r['mission']} (seed {r['seed']}): {r['data']:.0f} data units, {r['battery_used']:g} "
                 f"battery units, {r['steps']} slots, {'arrived' if r['arrived'] else 'NOT arrived'}"
                 for r in self.results]
        return lines + ["counters: " + ", ".join(f"{k} {v}" for k, v in self.counters.items())]

    def status_values(self):
        values = {"phase": self.phase, "mission": self.mission, "slot": self.slot, **self.counters}
        if self.phase != WAITING:
            data, used, steps = self.totals
            values.update(mission_data=float(data), mission_battery_used=float(used), mission_slots=int(steps),
                          battery=float(self.state.battery[0]))
        if self.results:
            last = self.results[-1]
            values.update(last_mission_data=last["data"], last_mission_battery_used=last["battery_used"],
                          last_mission_slots=last["steps"], missions_done=len(self.results))
        return values

    def publish_status(self, message="running", level=DiagnosticStatus.OK):
        if any(self.counters.get(k) for k in ("timeouts", "refused", "malformed", "undecodable")):
            level = max(level, DiagnosticStatus.WARN)
        super().publish_status(message, level)

    def publish_markers(self):
        s = self.scenario
        head = cv.header(self.slot, s.slot)
        markers = []
        for n, (ix0, iy0, ix1, iy1, height) in enumerate(self.world.city.buildings()):
            centre = Point((ix0 + ix1) * CELL / 2, (iy0 + iy1) * CELL / 2, height / 2)
            markers.append(Marker(head, "buildings", n, Marker.CUBE, Marker.ADD, Pose(centre),
                                  Vector3((ix1 - ix0) * CELL, (iy1 - iy0) * CELL, height),
                                  ColorRGBA(0.55, 0.55, 0.6, 0.9), Duration()))
        ends = [(*s.start, ColorRGBA(0.2, 0.4, 1.0, 1.0)), (*s.destination, ColorRGBA(0.1, 0.7, 0.2, 1.0))]
        for n, (x, y, colour) in enumerate(ends):
            markers.append(Marker(head, "start_destination", n, Marker.SPHERE, Marker.ADD,
                                  Pose(Point(float(x), float(y), s.altitude)), Vector3(12, 12, 12), colour, Duration()))
        if self.phase == FLYING:
            points = [Point(float(x), float(y), 0.0) for x, y in self.state.device_xy[0]]
            markers.append(Marker(head, "devices", 0, Marker.SPHERE_LIST, Marker.ADD, Pose(), Vector3(10, 10, 10),
                                  ColorRGBA(1.0, 0.5, 0.0, 1.0), Duration(), points=points))
        self.bus.publish(tp.MARKERS, MarkerArray(markers))
