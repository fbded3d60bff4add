"""Transitions (s, a, r, s', mask, mask', done) rebuilt exactly from a bag — from the graph or from ``collect``.

A mission is its ``/devices/positions`` message (the devices' ground positions, stamped with its first slot)
followed by one ``/mission/transition`` record per slot, which holds the slot's position, battery, SNRs, the
applied action, what each device delivered, the vector reward, both masks, the next position and the next slot's
SNRs. The buffers are inferred from the deliveries, slot by slot in the simulator's order, and each observation
is written by the simulator's own :func:`~uav_morl.sim.observation.observe_into`: the transitions equal, bit for
bit, those the simulator handed the replay buffer (tested).
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from msg_adapters import conversions as cv
from msg_adapters.transition import parse_transition
from uav_morl.bags.reader import read_bag
from msg_adapters import topics as tp
from uav_morl.scenario import Scenario
from uav_morl.sim.observation import observation_size, observe_into
from uav_morl.sim.uav import NUM_ACTIONS, battery_to_destination


@dataclass
class Transitions:
    obs: list = field(default_factory=list)
    action: list = field(default_factory=list)
    reward: list = field(default_factory=list)
    next_obs: list = field(default_factory=list)
    terminated: list = field(default_factory=list)
    mask: list = field(default_factory=list)
    next_mask: list = field(default_factory=list)
    missions: int = 0
    skipped: int = 0          # transitions of missions whose start (device positions) is not in the bag
    malformed: list = field(default_factory=list)   # why each refused transition record was refused

    def __len__(self) -> int:
        return len(self.action)

    def arrays(self) -> dict[str, np.ndarray]:
        k = len(self.obs[0]) if self.obs else 0
        return {"obs": np.array(self.obs, np.float32).reshape(-1, k),
                "action": np.array(self.action, np.int64),
                "reward": np.array(self.reward, np.float32).reshape(-1, 2),
                "next_obs": np.array(self.next_obs, np.float32).reshape(-1, k),
                "terminated": np.array(self.terminated, np.bool_),
                "mask": np.array(self.mask, np.uint8).reshape(-1, NUM_ACTIONS),
                "next_mask": np.array(self.next_mask, np.uint8).reshape(-1, NUM_ACTIONS)}


def observation(s: Scenario, xy, battery: float, remaining: np.ndarray, device_xy: np.ndarray,
                snr: np.ndarray) -> np.ndarray:
    out = np.zeros(observation_size(s.num_devices), np.float32)
    i, j = int(round(xy[0] / s.step_length)), int(round(xy[1] / s.step_length))
    fi, fj = s.destination_index
    observe_into(out, i * s.step_length, j * s.step_length, float(battery),
                 battery_to_destination(i, j, fi, fj, s.move_cost), remaining, device_xy,
                 np.asarray(snr, np.float64), s.altitude, fi * s.step_length, fj * s.step_length,
                 s.battery_capacity, s.initial_data, s.length_scale, s.snr_threshold_db)
    return out


def transitions_from_bags(paths, scenario: Scenario, damage: list | None = None) -> Transitions:
    """Every transition of every bag; a damaged bag contributes what it holds before the damage (reported in
    ``damage``; without a list, the first damage raises)."""
    out = Transitions()
    for path in paths:
        _one_bag(Path(path), scenario, out, damage)
    return out


def missions_of(path: Path, s: Scenario, damage, malformed: list | None = None) -> list[tuple[np.ndarray, list[dict]]]:
    """The bag's missions, each (device positions, its transition records in slot order).

    A record that does not parse or decode is refused and its reason appended to ``malformed`` (its mission then
    has a gap and is left out whole: without that slot the buffers after it are unknown); so is a positions message
    that is empty or holds another number of devices than the scenario (its mission is then not in the bag).

    A transition belongs to the mission with the latest start slot not after its own slot — not to whatever
    came before it in the file: a recorder may write a mission's last transition after the next mission's
    positions (they are published in the same instant on different topics)."""
    starts: dict[int, np.ndarray] = {}
    records: list[dict] = []
    undecodable: list = []
    for m in read_bag(path, topics={tp.DEVICE_POSITIONS, tp.TRANSITION}, damage=damage, undecodable=undecodable):
        try:
            if m.topic == tp.DEVICE_POSITIONS:
                xy = cv.parse_device_poses(m.msg)
                if len(xy) != s.num_devices:
                    raise cv.MalformedMessage(f"a mission with {len(xy):,} devices, the scenario has "
                                              f"{s.num_devices}")
                starts.setdefault(cv.slot_of(m.msg.header, s.slot), xy)   # a latched copy repeats the mission
            else:
                records.append(_fits(parse_transition(m.msg), s))
        except cv.MalformedMessage as err:
            if malformed is not None:
                malformed.append(f"{path.name}, {m.topic} logged at {m.log_time_ns} ns: {err}")
    if malformed is not None:
        malformed.extend(str(u) for u in undecodable)
    order = sorted(starts)
    missions = {t0: (starts[t0], []) for t0 in order}
    for tr in sorted(records, key=lambda r: r["slot"]):
        owner = max((t0 for t0 in order if t0 <= tr["slot"]), default=None)
        if owner is not None:
            missions[owner][1].append(tr)
    return [missions[t0] for t0 in order]


def _fits(tr: dict, s: Scenario) -> dict:
    """A record of this scenario: its devices, positions on the area, a battery in [0, b0]."""
    if len(tr["snr"]) != s.num_devices:
        raise cv.MalformedMessage(f"a record of {len(tr['snr'])} devices, the scenario has {s.num_devices}")
    for key in ("position", "next_position"):
        x, y = tr[key]
        if not (0 <= x <= s.area_x and 0 <= y <= s.area_y):
            raise cv.MalformedMessage(f"{key} ({x:g}, {y:g}) m lies off the area")
    if not 0 <= tr["battery"] <= s.battery_capacity:
        raise cv.MalformedMessage(f"battery {tr['battery']:g} outside [0, {s.battery_capacity:g}]")
    return tr


def _one_bag(path: Path, s: Scenario, out: Transitions, damage) -> None:
    for device_xy, records in missions_of(path, s, damage, out.malformed):   # every record holds every field
        out.missions += 1
        if not records or [tr["step"] for tr in records] != list(range(len(records))):
            out.skipped += len(records)                       # joined late or a gap: the buffers are unknown
            continue
        remaining = np.full(s.num_devices, s.initial_data)
        for tr in records:
            out.obs.append(observation(s, tr["position"], tr["battery"], remaining, device_xy, tr["snr"]))
            remaining = remaining - np.asarray(tr["collected_by_device"], np.float64)
            out.next_obs.append(observation(s, tr["next_position"], tr["battery"] - tr["energy"], remaining,
                                            device_xy, tr["next_snr"]))
            out.action.append(tr["action"])
            out.reward.append(np.asarray(tr["reward"], np.float64).astype(np.float32))
            out.terminated.append(bool(tr["terminated"]))
            out.mask.append(tr["mask"])
            out.next_mask.append(tr["next_mask"])
