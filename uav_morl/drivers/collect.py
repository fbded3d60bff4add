"""``uav-morl collect``: missions flown by the batched simulator, written as bags of the graph's topics.

The same topics and types as a bag recorded from the node graph — per mission ``/devices/positions`` and the
behaviour's ``/preference``; per slot ``/uav/pose``, ``/uav/battery``, ``/channel/snr``, ``/devices/collected``,
``/devices/buffers`` and ``/mission/transition`` — so either kind trains the learner (``train --from-bags``) and
replays in Rerun. Missions are written whole, one after the other, on a slot clock that runs on across them (one
empty slot between missions, as in the graph); ``--lean`` writes only what training needs (positions and
transitions).
"""

import time
from pathlib import Path
from typing import Callable

import numpy as np
from tqdm import tqdm

from msg_adapters import conversions as cv
from msg_adapters import transition as tr
from msg_adapters.builtin_interfaces import Time
from msg_adapters.cdr_template import CdrTemplate
from msg_adapters.geometry_msgs import PoseArray, PoseStamped
from msg_adapters.sensor_msgs import BatteryState
from msg_adapters.std_msgs import Float32MultiArray, Float64MultiArray
from uav_morl.bags.bulk_writer import BulkBagWriter
from msg_adapters import topics as tp
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.uav import NUM_ACTIONS
from uav_morl.sim.world import World

NS = 1_000_000_000


def behaviour(name: str, scenario, greedy: bool = False, temperature: float = 1.0, seed: int = 0):
    """``act(obs, mask, preference) -> actions`` for a batch: a MOSAC checkpoint, ``naive`` (N drawn per call) or
    ``random`` (uniform over the valid actions)."""
    rng = np.random.default_rng(seed)
    if name == "random":
        return lambda obs, mask, w: (rng.random(mask.shape) * mask).argmax(axis=1)
    if name == "naive":
        raise ValueError("collect --policy naive: use a MOSAC checkpoint or 'random' (the Naive rule is stateful "
                         "per mission; fly it over the graph with `uav-morl launch --policy naive --record`)")
    import torch

    from uav_morl.learn.mosac import masked_policy
    from uav_morl.learn.policy import MosacPolicy
    policy = MosacPolicy.load(name, scenario, greedy=greedy, seed=seed)
    gen = torch.Generator().manual_seed(seed)

    def act(obs, mask, w):
        if greedy:
            return policy.act_batch(obs, mask, w)
        with torch.no_grad():
            logits = policy.actor(torch.from_numpy(obs), torch.from_numpy(w))
        pi, _ = masked_policy(logits, torch.from_numpy(mask).bool(), temperature)
        return torch.multinomial(pi, 1, generator=gen).squeeze(-1).numpy()
    return act


class MissionLog:
    """The slots of every mission in flight, one row per slot, written to the bag when its mission ends."""

    def __init__(self, num_envs: int, max_steps: int, num_devices: int):
        n, t, k = num_envs, max_steps + 1, num_devices
        self.length = np.zeros(n, np.int64)
        self.device_xy = np.zeros((n, k, 2))
        self.preference = np.zeros((n, 2))
        f8 = lambda *shape: np.zeros((n, t) + shape)           # noqa: E731
        self.position, self.next_position = f8(2), f8(2)
        self.battery, self.collected, self.energy = f8(), f8(), f8()
        self.snr, self.next_snr, self.reward = f8(k), f8(k), f8(2)
        self.asked, self.action, self.granted = (np.zeros((n, t), np.int64) for _ in range(3))
        self.refused, self.terminated, self.truncated = (np.zeros((n, t), np.bool_) for _ in range(3))
        self.mask, self.next_mask = np.zeros((n, t, NUM_ACTIONS), np.uint8), np.zeros((n, t, NUM_ACTIONS), np.uint8)

    def begin(self, e: int, device_xy: np.ndarray, preference: np.ndarray) -> None:
        self.length[e] = 0
        self.device_xy[e], self.preference[e] = device_xy, preference

    def slot(self, **values) -> None:
        """One slot of every scenario: each value has a leading scenario axis."""
        rows = np.arange(len(self.length)), self.length
        for name, value in values.items():
            getattr(self, name)[rows] = value
        self.length += 1


def collect(world: World, act: Callable, episodes: int, out: str | Path, num_envs: int = 16, seed: int = 0,
            preference=None, lean: bool = False, show_progress: bool = True,
            on_transition: Callable | None = None) -> dict:
    """Fly ``episodes`` missions and write them to ``out`` (a .mcap file, or a folder for ``collect_<seed>.mcap``).

    ``on_transition(obs, action, reward, next_obs, terminated, mask, next_mask)`` sees what a replay buffer would
    store, batch by batch (the round-trip test compares it with what the bag gives back)."""
    s = world.scenario
    path = bag_path(out, seed)
    rng = np.random.default_rng(seed + 7)
    batch = HarvestBatch(num_envs, world=world)
    obs, info = batch.reset(seed=seed)
    mask = info["action_mask"]

    def draw_preference():
        if preference is not None:
            return np.asarray(preference, np.float32) / np.sum(preference)
        e = rng.exponential(size=2)
        return (e / e.sum()).astype(np.float32)

    w = np.stack([draw_preference() for _ in range(num_envs)])
    log = MissionLog(num_envs, s.max_steps, s.num_devices)
    for e in range(num_envs):
        log.begin(e, batch.state.device_xy[e], w[e])
    written = {"missions": 0, "slots": 0, "messages": 0}
    clock = {"slot": 0}
    started = time.perf_counter()
    bar = tqdm(total=episodes, unit="mission", disable=not show_progress, desc="collect")
    with BulkBagWriter(path) as bag:
        writer = MissionWriter(bag, s, lean)
        while written["missions"] < episodes:
            st = batch.state
            position, battery, snr = st.position * s.step_length, st.battery.copy(), st.snr_db.copy()
            actions = np.asarray(act(obs, mask, w), np.int64)
            next_obs, reward, term, trunc, info = batch.step(actions)
            final_obs, final_mask = info["final_obs"], info["final_mask"]
            if on_transition is not None:
                on_transition(obs, info["applied"].copy(), reward, final_obs, term, mask, final_mask)
            next_position, next_snr = batch.state.position * s.step_length, batch.state.snr_db.copy()
            done = np.asarray(info.get("episode_done", []), np.int64)
            if len(done):
                next_position[done] = info["final_position"] * s.step_length
                next_snr[done] = info["final_snr_db"]
            log.slot(position=position, battery=battery, snr=snr, asked=actions, action=info["applied"],
                     refused=info["refused"], collected=info["collected"], granted=info["granted"],
                     energy=info["energy"], reward=reward, mask=mask, next_mask=final_mask,
                     next_position=next_position, next_snr=next_snr, terminated=term, truncated=trunc)
            for e in sorted(done.tolist()):
                if written["missions"] < episodes:
                    writer.mission(log, e, clock, written)
                    bar.update(1)
                w[e] = draw_preference()
                log.begin(e, batch.state.device_xy[e], w[e])
            obs, mask = next_obs, info["action_mask"]
        written["messages"] = bag.messages
    bar.close()
    written["seconds"] = time.perf_counter() - started
    written["path"] = str(path)
    return written


def bag_path(out: str | Path, seed: int) -> Path:
    """The bag ``collect`` writes: ``out`` itself when it names a .mcap file, else ``out/collect_<seed>.mcap``."""
    out = Path(out)
    return out if out.suffix == ".mcap" else out / f"collect_{seed}.mcap"


class MissionWriter:
    """A finished mission's messages, built vectorised (:class:`~msg_adapters.cdr_template.CdrTemplate`): per
    mission ``/devices/positions`` and ``/preference``; per slot the pose, battery, SNRs, buffers, deliveries
    (unless lean) and the transition record."""

    def __init__(self, bag: BulkBagWriter, s, lean: bool):
        self.bag, self.s, self.lean = bag, s, lean
        k = s.num_devices
        stamp = {"sec": ("i4", 1), "nanosec": ("u4", 1)}
        self.pose = CdrTemplate(lambda sec, nanosec, x, y: _stamped(cv.uav_pose(x, y, s.altitude, 0, s.slot), sec,
                                                                    nanosec), {**stamp, "x": ("f8", 1), "y": ("f8", 1)})
        self.battery = CdrTemplate(lambda sec, nanosec, charge, percentage: _battery(s, sec, nanosec, charge,
                                                                                     percentage),
                                   {**stamp, "charge": ("f4", 1), "percentage": ("f4", 1)})
        self.positions = CdrTemplate(
            lambda sec, nanosec, **xy: _stamped(cv.device_poses(np.array([[xy[f"x{d}"], xy[f"y{d}"]] for d in range(k)]),
                                                                0, s.slot), sec, nanosec),
            {**stamp, **{f"{c}{d}": ("f8", 1) for d in range(k) for c in "xy"}})
        self.preference = CdrTemplate(lambda w: cv.preference_message(w), {"w": ("f4", 2)})
        self.arrays: dict[int, CdrTemplate] = {}              # per number of digits of the slot label
        self.transition = tr.cdr_template(k)
        self.where = tr.offsets(k)

    def device_array(self, digits: int) -> CdrTemplate:
        if digits not in self.arrays:
            self.arrays[digits] = CdrTemplate(lambda slot, values: cv.device_array(np.atleast_1d(values), int(slot)),
                                              {"slot": ("digits", digits), "values": ("f8", self.s.num_devices)})
        return self.arrays[digits]

    def mission(self, log: MissionLog, e: int, clock: dict, written: dict) -> None:
        s, bag, n = self.s, self.bag, int(log.length[e])
        t0 = clock["slot"]
        start = int(t0 * s.slot * NS)
        sec0, nsec0 = _stamp(np.array([t0 * s.slot]))
        xy = log.device_xy[e]
        opening = {f"x{d}": xy[d:d + 1, 0] for d in range(s.num_devices)}
        opening.update({f"y{d}": xy[d:d + 1, 1] for d in range(s.num_devices)})
        bag.write_slots(np.array([start], np.uint64), [
            (tp.DEVICE_POSITIONS, self.positions.fill(1, sec=sec0, nanosec=nsec0, **opening), PoseArray),
            (tp.PREFERENCE, self.preference.fill(1, w=log.preference[e][None]), Float32MultiArray)])
        slots = t0 + np.arange(n)
        sec, nanosec = _stamp(slots * s.slot)
        stamps = (slots * s.slot * NS).astype(np.uint64)
        pick = lambda name: getattr(log, name)[e, :n]             # noqa: E731
        delivered = np.zeros((n, s.num_devices))
        served = pick("granted") >= 0
        delivered[np.flatnonzero(served), pick("granted")[served]] = pick("collected")[served]
        # what each device holds at the start of each slot, subtracted slot by slot as the devices do (bit for bit)
        remaining = np.subtract.accumulate(np.vstack([np.full((1, s.num_devices), s.initial_data), delivered]),
                                           axis=0)[:-1]
        record = np.empty((n, tr.record_size(s.num_devices)))
        columns = {"slot": slots, "mission": np.full(n, written["missions"]), "step": np.arange(n),
                   "timed_out": np.zeros(n), "collected_by_device": delivered,
                   "preference": np.broadcast_to(log.preference[e], (n, 2))}
        for name, where in self.where.items():
            value = columns[name] if name in columns else pick(name)
            record[:, where] = np.asarray(value, np.float64).reshape(n, -1)
        transition = self.transition.fill(n, data=record)
        if self.lean:
            bag.write_slots(stamps, [(tp.TRANSITION, transition, Float64MultiArray)])
        else:
            position, battery = pick("position"), pick("battery")
            pose = self.pose.fill(n, sec=sec, nanosec=nanosec, x=position[:, 0], y=position[:, 1])
            charge = self.battery.fill(n, sec=sec, nanosec=nanosec, charge=battery,
                                       percentage=battery / s.battery_capacity)
            # the per-device arrays' "slot=<n>" label grows a digit at each power of ten: one template per width
            width = np.searchsorted(_POWERS_OF_TEN, slots, side="right") + 1
            for digits in np.unique(width):
                rows = np.flatnonzero(width == digits)
                a, b = int(rows[0]), int(rows[-1]) + 1
                array = self.device_array(int(digits))
                bag.write_slots(stamps[a:b], [
                    (tp.UAV_POSE, pose[a:b], PoseStamped), (tp.UAV_BATTERY, charge[a:b], BatteryState),
                    (tp.CHANNEL_SNR, array.fill(b - a, slot=slots[a:b], values=pick("snr")[a:b]), Float64MultiArray),
                    (tp.DEVICE_BUFFERS, array.fill(b - a, slot=slots[a:b], values=remaining[a:b]), Float64MultiArray),
                    (tp.DEVICE_COLLECTED, array.fill(b - a, slot=slots[a:b], values=delivered[a:b]),
                     Float64MultiArray),
                    (tp.TRANSITION, transition[a:b], Float64MultiArray)])
        clock["slot"] = t0 + n + 1
        written["missions"] += 1
        written["slots"] += n


_POWERS_OF_TEN = 10 ** np.arange(1, 19, dtype=np.int64)


def _stamp(seconds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``builtin_interfaces/Time`` fields of sim times, as :meth:`Time.from_seconds` computes them."""
    sec = np.floor(seconds)
    return sec, np.round((seconds - sec) * 1e9)


def _stamped(msg, sec, nanosec):
    msg.header.stamp = Time(sec, nanosec)
    return msg


def _battery(s, sec, nanosec, charge, percentage):
    msg = _stamped(cv.battery_state(charge, s.battery_capacity, 0, s.slot), sec, nanosec)
    msg.percentage = percentage
    return msg
