"""N harvesting scenarios stepped at once, with auto-reset: the training form of ``Harvest-v0``.

Scenario ``e`` owns its generator, seeded like a single :class:`~uav_morl.sim.env.HarvestEnv` reset with the
same seed, and draws its placements in the same order, so the trajectories equal those of N single
environments that reset themselves after each episode (``test_batch.py`` checks this bit for bit).

Auto-reset happens in the same step: where an episode ends, ``step`` returns the first observation of the next
one and puts the last observation of the finished one (and its mask) in ``info["final_obs"]`` and
``info["final_mask"]``, which is what a replay buffer stores as s'.

**Exploring starts** (training only, off by default). With ``exploring_starts = p``, each new episode starts, with
probability p, from a random state instead of (p_I, b0, full buffers): a uniformly random lattice point other
than p_F (and within the battery's reach of it), a battery drawn uniformly on the grid of the hover cost (0.5
units) between what that point needs to reach p_F (b_SC) and
b0, and each device's buffer, with probability ½, drained to a uniform fraction of D0. The MDP is unchanged —
these are states a mission can be in — but the learner now sees states near p_F with battery to spare, where
"go home now" visibly saves energy; from p_I alone a high-entropy policy almost never gets there early, and
every action then spends the whole battery alike (the plateau described in README, "Where the learner stands").
``info["episode_exploring"]`` flags the finished episodes that started that way.
"""

from pathlib import Path
from typing import Any, Sequence

import numpy as np
from gymnasium.utils import seeding

from uav_morl.scenario import Scenario
from uav_morl.sim.env import resolve_scenario
from uav_morl.sim.observation import observation_size
from uav_morl.sim.devices import draw_placement
from uav_morl.sim.family import Family, Mission
from uav_morl.sim.transition import BatchState, Rows, advance, begin
from uav_morl.sim.uav import NUM_ACTIONS
from uav_morl.sim.world import World, world_for


class HarvestBatch:
    """``num_envs`` independent episodes of one scenario — or, with ``family``, each of a scenario drawn from the
    family for it — advanced by one compiled call per step."""

    def __init__(self, num_envs: int, scenario: Scenario | str | Path | None = None, world: World | None = None,
                 exploring_starts: float = 0.0, family: Family | None = None):
        if int(num_envs) != num_envs or num_envs <= 0:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if not 0.0 <= exploring_starts <= 1.0:
            raise ValueError(f"exploring_starts must be a probability in [0, 1], got {exploring_starts!r}")
        self.exploring_starts = float(exploring_starts)
        self.family = family
        if family is not None:
            self.scenario = family.base.replace(num_devices=family.num_devices[1])
            self.cities = family.city_worlds()
            self.world = self.cities[0]
        else:
            self.scenario = resolve_scenario(scenario) if world is None else world.scenario
            self.world = world if world is not None else world_for(self.scenario)
            self.cities = [self.world]
        n, k, s = int(num_envs), self.scenario.num_devices, self.scenario
        self.num_envs = n
        self.los_tables = _stacked([w.los for w in self.cities])
        self.rows = Rows.alike(n, self.world.physics, k)
        s_mission = Mission(k, s.battery_capacity, s.initial_data, s.start_index, s.destination_index, 0)
        self.missions: list[Mission] = [s_mission] * n      # each row's scenario (a family's draws)
        self.state = BatchState.empty(n, k, s.max_steps)
        self.obs = np.zeros((n, observation_size(k)), np.float32)
        self.mask = np.zeros((n, NUM_ACTIONS), np.uint8)
        self._reward = np.zeros((n, 2), np.float64)
        self._terminated = np.zeros(n, np.bool_)
        self._truncated = np.zeros(n, np.bool_)
        self._refused = np.zeros(n, np.bool_)
        self._collected = np.zeros(n)
        self._energy = np.zeros(n)
        self._granted = np.zeros(n, np.int64)
        self._applied = np.zeros(n, np.int64)
        self._episode = np.zeros((n, 3))  # data, battery used, length of the running episodes
        self.exploring = np.zeros(n, np.bool_)   # the running episode started from a random state
        self._rngs: list[np.random.Generator] = []

    def reset(self, seed: int | Sequence[int] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start every scenario; ``seed`` = s gives scenario e the seed s + e (a list gives one each)."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif np.isscalar(seed):
            seeds = [int(seed) + e for e in range(self.num_envs)]
        else:
            seeds = [int(v) for v in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed list has {len(seeds)} entries for num_envs = {self.num_envs}")
        self._rngs = [seeding.np_random(v)[0] for v in seeds]
        self._restart(np.arange(self.num_envs))
        return self.obs.copy(), {"action_mask": self.mask.copy()}

    def _restart(self, which: np.ndarray) -> None:
        st = self.state
        for e in which:
            if self.family is not None:
                self._draw_mission(e)
            else:
                cells, shadowing = self.world.draw_episode(self._rngs[e])
                st.device_cell[e] = cells
                st.device_xy[e] = self.world.free_xy[cells]
                st.shadowing[e] = shadowing
        for e in which:
            m = self.missions[e]
            st.position[e] = m.start
            st.battery[e] = m.battery_capacity
            st.remaining[e, :m.num_devices] = m.initial_data
            st.remaining[e, m.num_devices:] = 0.0
        st.step[which] = 0
        self.exploring[which] = False
        if self.exploring_starts > 0.0:
            for e in which:
                if self._rngs[e].random() < self.exploring_starts:
                    self._random_start(e)
        self._episode[which] = 0.0
        begin(which.astype(np.int64), *st.arrays(), self.los_tables, self.world.physics, *self.rows, self.obs,
              self.mask)

    def _draw_mission(self, e: int) -> None:
        """Row ``e``'s next mission: a scenario of the family, then its placement and draws, as a single
        environment of that scenario would draw them from the same generator."""
        st, rng = self.state, self._rngs[e]
        m = self.missions[e] = self.family.draw(rng)
        world, k = self.cities[m.city], m.num_devices
        cells = draw_placement(rng, len(world.free_cells), k)
        st.device_cell[e] = 0
        st.device_cell[e, :k] = cells
        st.device_xy[e] = 0.0
        st.device_xy[e, :k] = world.free_xy[cells]
        st.shadowing[e] = 0.0
        st.shadowing[e, :, :k] = rng.standard_normal((self.scenario.max_steps + 1, k))
        self._set_row(e, m)

    def _set_row(self, e: int, m: Mission) -> None:
        """Row ``e`` of :class:`Rows`, what the compiled core reads of the mission ``m``."""
        r = self.rows
        r.destination[e] = m.destination
        r.battery_capacity[e], r.initial_data[e] = m.battery_capacity, m.initial_data
        r.total_data[e] = m.num_devices * m.initial_data
        r.devices[e], r.city[e] = m.num_devices, m.city

    def _random_start(self, e: int) -> None:
        st, s, m, rng = self.state, self.scenario, self.missions[e], self._rngs[e]
        (ni, nj), (fi, fj), b0, k = s.lattice_shape, m.destination, m.battery_capacity, m.num_devices
        while True:
            i, j = int(rng.integers(ni)), int(rng.integers(nj))
            b_sc = s.move_cost * (abs(i - fi) + abs(j - fj))
            if (i, j) != (fi, fj) and b_sc <= b0:
                break
        grid = s.hover_cost
        st.position[e] = (i, j)
        st.battery[e] = b_sc + grid * int(rng.integers(int((b0 - b_sc) / grid) + 1))
        drained = rng.random(k) < 0.5
        st.remaining[e, :k] = np.where(drained, m.initial_data * rng.random(k), m.initial_data)
        self.exploring[e] = True

    STATE_FIELDS = ("position", "battery", "remaining", "step", "device_cell", "device_xy", "shadowing", "snr_db", "los")

    def state_dict(self) -> dict[str, Any]:
        """Everything in flight (arrays, generators, running totals), for a checkpoint that resumes exactly."""
        return {"arrays": {name: getattr(self.state, name).copy() for name in self.STATE_FIELDS},
                "rngs": [g.bit_generator.state for g in self._rngs], "episode": self._episode.copy(),
                "obs": self.obs.copy(), "mask": self.mask.copy(), "exploring": self.exploring.copy(),
                "missions": [[m.num_devices, m.battery_capacity, m.initial_data, *m.start, *m.destination, m.city]
                             for m in self.missions]}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for name in self.STATE_FIELDS:
            getattr(self.state, name)[...] = np.asarray(state["arrays"][name])
        self._rngs = [seeding.np_random(0)[0] for _ in state["rngs"]]
        for g, s in zip(self._rngs, state["rngs"]):
            g.bit_generator.state = s
        self._episode[...] = np.asarray(state["episode"])
        self.obs[...] = np.asarray(state["obs"])
        self.mask[...] = np.asarray(state["mask"])
        if "exploring" in state:
            self.exploring[...] = np.asarray(state["exploring"])
        if "missions" in state:           # the rows the core reads follow from the missions
            self.missions = [Mission(int(k), float(b), float(d), (int(si), int(sj)), (int(fi), int(fj)), int(c))
                             for k, b, d, si, sj, fi, fj, c in state["missions"]]
            for e, m in enumerate(self.missions):
                self._set_row(e, m)

    def step(self, actions: np.ndarray):
        """Advance every scenario one slot. Returns ``obs, reward (N, 2) float32, terminated, truncated, info``."""
        actions = np.asarray(actions, dtype=np.int64)
        if actions.shape != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs},), got {actions.shape}")
        advance(actions, *self.state.arrays(), self.los_tables, self.world.physics, *self.rows, self.obs, self.mask,
                self._reward, self._terminated, self._truncated, self._collected, self._energy, self._granted,
                self._applied, self._refused)
        self._episode[:, 0] += self._collected
        self._episode[:, 1] += self._energy
        self._episode[:, 2] += 1.0
        done = self._terminated | self._truncated
        info: dict[str, Any] = {"final_obs": self.obs.copy(), "final_mask": self.mask.copy(),
                                "collected": self._collected.copy(), "energy": self._energy.copy(),
                                "granted": self._granted.copy(), "applied": self._applied.copy(),
                                "refused": self._refused.copy()}
        if done.any():
            which = np.flatnonzero(done)
            info["episode_done"] = which
            st = self.state                                  # the finished episodes' last state, before the reset
            info["final_position"] = st.position[which].copy()
            info["final_battery"] = st.battery[which].copy()
            info["final_snr_db"] = st.snr_db[which].copy()
            info["episode"] = self._episode[which].copy()   # columns: data, battery used, length
            info["episode_exploring"] = self.exploring[which].copy()
            self._restart(which)
        info["action_mask"] = self.mask.copy()
        if self.family is not None:
            info["devices"] = self.rows.devices.copy()               # each row's K (its mission's, after a reset)
        return (self.obs.copy(), self._reward.astype(np.float32), self._terminated.copy(),
                self._truncated.copy(), info)


def _stacked(tables: list[np.ndarray]) -> np.ndarray:
    """The cities' LoS tables in one array (C, most free cells, lattice points), padded with False."""
    if len(tables) == 1:
        return tables[0][None]
    out = np.zeros((len(tables), max(t.shape[0] for t in tables), tables[0].shape[1]), np.bool_)
    for c, t in enumerate(tables):
        out[c, :t.shape[0]] = t
    return out
