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
from uav_morl.bags.writer import BagWriter
from uav_morl.nodes import topics as tp
from uav_morl.sim.batch import HarvestBatch
from uav_morl.sim.uav import NUM_ACTIONS, action_mask_into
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
    """The slots of one mission in flight, written to the bag when it ends."""

    def __init__(self, device_xy, preference):
        self.device_xy = device_xy.copy()
        self.preference = preference.copy()
        self.slots: list[dict] = []


def collect(world: World, act: Callable, episodes: int, out: str | Path, num_envs: int = 16, seed: int = 0,
            preference=None, lean: bool = False, show_progress: bool = True,
            on_transition: Callable | None = None) -> dict:
    """Fly ``episodes`` missions and write them to ``out`` (a .mcap file, or a folder for ``collect_<seed>.mcap``).

    ``on_transition(obs, action, reward, next_obs, terminated, mask, next_mask)`` sees what a replay buffer would
    store, batch by batch (the round-trip test compares it with what the bag gives back)."""
    s = world.scenario
    out = Path(out)
    path = out if out.suffix == ".mcap" else out / f"collect_{seed}.mcap"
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
    logs = [MissionLog(batch.state.device_xy[e], w[e]) for e in range(num_envs)]
    written = {"missions": 0, "slots": 0, "messages": 0}
    clock = {"slot": 0}
    started = time.perf_counter()
    bar = tqdm(total=episodes, unit="mission", disable=not show_progress, desc="collect")
    with BagWriter(path) as bag:
        while written["missions"] < episodes:
            st = batch.state
            before = {"position": st.position.copy(), "battery": st.battery.copy(), "snr": st.snr_db.copy()}
            actions = np.asarray(act(obs, mask, w), np.int64)
            next_obs, reward, term, trunc, info = batch.step(actions)
            final_obs, final_mask = info["final_obs"], info["final_mask"]
            if on_transition is not None:
                on_transition(obs, info["applied"].copy(), reward, final_obs, term, mask, final_mask)
            done = set(info.get("episode_done", []))
            for e in range(num_envs):
                if e in done:
                    k = list(info["episode_done"]).index(e)
                    nxt_pos, nxt_snr = info["final_position"][k], info["final_snr_db"][k]
                else:
                    nxt_pos, nxt_snr = batch.state.position[e], batch.state.snr_db[e]
                logs[e].slots.append({
                    "position": [float(before["position"][e, 0] * s.step_length),
                                 float(before["position"][e, 1] * s.step_length)],
                    "battery": float(before["battery"][e]), "snr": [float(v) for v in before["snr"][e]],
                    "asked": int(actions[e]), "action": int(info["applied"][e]),
                    "refused": bool(info["refused"][e]), "collected": float(info["collected"][e]),
                    "granted": int(info["granted"][e]), "energy": float(info["energy"][e]),
                    "reward": [float(reward[e, 0]), float(reward[e, 1])],
                    "mask": [int(v) for v in mask[e]], "next_mask": [int(v) for v in final_mask[e]],
                    "next_position": [float(nxt_pos[0] * s.step_length), float(nxt_pos[1] * s.step_length)],
                    "next_snr": [float(v) for v in nxt_snr], "terminated": bool(term[e]),
                    "truncated": bool(trunc[e])})
            for e in sorted(done):
                if written["missions"] < episodes:
                    _write_mission(bag, s, logs[e], clock, written, lean)
                    bar.update(1)
                w[e] = draw_preference()
                logs[e] = MissionLog(batch.state.device_xy[e], w[e])
            obs, mask = next_obs, info["action_mask"]
        written["messages"] = bag.messages
    bar.close()
    written["seconds"] = time.perf_counter() - started
    written["path"] = str(path)
    return written


def _write_mission(bag: BagWriter, s, log: MissionLog, clock: dict, written: dict, lean: bool) -> None:
    t0 = clock["slot"]
    k = s.num_devices
    start = int(t0 * s.slot * NS)
    bag.write(tp.DEVICE_POSITIONS, cv.device_poses(log.device_xy, t0, s.slot), start)
    bag.write(tp.PREFERENCE, cv.preference_message(log.preference), start)
    remaining = np.full(k, s.initial_data)
    for n, rec in enumerate(log.slots):
        t = t0 + n
        stamp = int(t * s.slot * NS)
        collected = np.zeros(k)
        if rec["granted"] >= 0:
            collected[rec["granted"]] = rec["collected"]
        if not lean:
            bag.write(tp.UAV_POSE, cv.uav_pose(*rec["position"], s.altitude, t, s.slot), stamp)
            bag.write(tp.UAV_BATTERY, cv.battery_state(rec["battery"], s.battery_capacity, t, s.slot), stamp)
            bag.write(tp.CHANNEL_SNR, cv.device_array(rec["snr"], t), stamp)
            bag.write(tp.DEVICE_BUFFERS, cv.device_array(remaining, t), stamp)
        remaining = remaining - collected
        if not lean:
            bag.write(tp.DEVICE_COLLECTED, cv.device_array(collected, t), stamp)
        bag.write(tp.TRANSITION, cv.json_message(
            slot=t, mission=written["missions"], step=n, asked=rec["asked"], action=rec["action"],
            refused=rec["refused"], timed_out=False, collected=rec["collected"],
            collected_by_device=[float(v) for v in collected], energy=rec["energy"], reward=rec["reward"],
            mask=rec["mask"], next_mask=rec["next_mask"], position=rec["position"],
            next_position=rec["next_position"], battery=rec["battery"], snr=rec["snr"], next_snr=rec["next_snr"],
            terminated=rec["terminated"], truncated=rec["truncated"],
            preference=[float(v) for v in log.preference]), stamp)
    clock["slot"] = t0 + len(log.slots) + 1
    written["missions"] += 1
    written["slots"] += len(log.slots)
