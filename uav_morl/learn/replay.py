"""A preallocated replay buffer of transitions (s, a, r, s', mask, mask', done), stored as torch tensors.

Masks are stored for both states: the actor's loss needs π(·|s, w) over the valid actions of s, the critic
target needs π(·|s', w) over those of s'. ``not_done`` is 0 only for a true termination (arrival); a truncated
episode still bootstraps. Sampling uses the buffer's own ``torch.Generator``, so a resumed run draws the same
batches.

**n-step returns** (``n_step`` > 1, not in the paper): the trainer adds one row per parallel scenario per step,
always in the same order, so the next transition of the scenario in row i is row i + ``streams``. A sample then
sums the vector rewards of up to n consecutive transitions of one mission, r_t + γ r_{t+1} + … + γ^{m−1} r_{t+m−1}
(m ≤ n, cut where the mission ends), and returns the state, mask and done flag after the last of them, with
``not_done`` scaled by γ^{m−1} — so eq. (20)'s γ·not_done becomes γ^m and the critic target is the n-step one
(the entropy bonus is taken at the bootstrap state only). The newest n − 1 rows of each stream are not sampled
until their successors exist. With n = 1 (the default) this is the paper's one-step target, bit for bit.

**Returns-to-go** (``returns=True``, for self-imitation; not in the paper): when a stream's mission arrives, every
row of it gets its discounted vector return-to-go G_t = Σ_k γ^k r_{t+k} and is marked valid; ``sample`` then also
returns ``ret`` and ``ret_valid``. Rows of a mission still in flight, or cut by the step cap (its tail unknown),
stay invalid. Like n-step returns this relies on one row per stream per ``add``. ``add``'s ``eligible`` (per row)
restricts the returns to chosen missions: a mission any of whose rows was added as not eligible stays invalid
(the trainer's ``self_imitation_source: planned``). With ``preferences=True`` each row also keeps the preference its
mission was flown for (``add``'s ``preference``), and ``sample`` returns it after ``ret_valid`` (self-imitation at
the mission's own preference, the trainer's ``self_imitation_own_preference``).
"""

import numpy as np
import torch


class ReplayBuffer:
    FIELDS = ("obs", "action", "reward", "next_obs", "not_done", "mask", "next_mask")

    def __init__(self, capacity: int, obs_dim: int, num_actions: int, num_objectives: int = 2, seed: int = 0,
                 n_step: int = 1, gamma: float = 1.0, streams: int = 1, returns: bool = False,
                 preferences: bool = False):
        if capacity <= 0:
            raise ValueError(f"replay capacity must be positive, got {capacity}")
        if n_step < 1:
            raise ValueError(f"n_step must be at least 1, got {n_step}")
        if streams < 1:
            raise ValueError(f"streams must be at least 1, got {streams}")
        self.capacity = int(capacity)
        self.n_step, self.gamma, self.streams = int(n_step), float(gamma), int(streams)
        self.returns = bool(returns)
        self.preferences = bool(preferences)
        if self.preferences and not self.returns:
            raise ValueError("preferences=True keeps the missions' preferences beside their returns: needs returns=True")
        if self.preferences:
            self.ret_preference = torch.zeros(capacity, num_objectives)
        if self.returns:
            self.ret = torch.zeros(capacity, num_objectives)
            self.ret_valid = torch.zeros(capacity, dtype=torch.bool)
            self.mission_start = np.zeros(self.streams, np.int64)     # first row of each stream's mission in flight
            self.mission_length = np.zeros(self.streams, np.int64)    # its rows so far; −1: began before a resume
                                                                      # that knew nothing of it (never valid)
            self.mission_eligible = np.ones(self.streams, np.bool_)   # every row of it added as eligible
        self.ends = torch.zeros(capacity, dtype=torch.bool)     # the mission ends with this row (arrival or cap)
        self.obs = torch.zeros(capacity, obs_dim)
        self.next_obs = torch.zeros(capacity, obs_dim)
        self.action = torch.zeros(capacity, dtype=torch.int64)
        self.reward = torch.zeros(capacity, num_objectives)
        self.not_done = torch.zeros(capacity)
        self.mask = torch.zeros(capacity, num_actions, dtype=torch.bool)
        self.next_mask = torch.zeros(capacity, num_actions, dtype=torch.bool)
        self.size = 0
        self.cursor = 0
        self.generator = torch.Generator().manual_seed(seed)

    def __len__(self) -> int:
        return self.size

    def add(self, obs, action, reward, next_obs, terminated, mask, next_mask, ends=None, eligible=None,
            preference=None) -> None:
        """Append a batch of transitions (numpy arrays or tensors with a leading batch axis).

        ``ends`` marks rows after which their mission does not go on (terminated or truncated); it defaults to
        ``terminated``. ``eligible`` (returns-to-go only; default all True) marks rows whose mission may get its
        returns; ``preference`` (with ``preferences=True``, required) the preference each row's mission is flown for.
        With n-step returns every call must add one row per stream, in the same stream order.
        """
        n = len(action)
        if (self.n_step > 1 or self.returns) and n != self.streams:
            what = f"n_step = {self.n_step}" if self.n_step > 1 else "returns-to-go"
            raise ValueError(f"with {what} each add must hold one row per stream ({self.streams}), got {n} rows")
        if self.preferences and preference is None:
            raise ValueError("this buffer keeps the missions' preferences: add(..., preference=) is required")
        idx = (torch.arange(n) + self.cursor) % self.capacity
        if self.preferences:
            self.ret_preference[idx] = torch.as_tensor(preference, dtype=torch.float32)
        self.obs[idx] = torch.as_tensor(obs, dtype=torch.float32)
        self.action[idx] = torch.as_tensor(action, dtype=torch.int64)
        self.reward[idx] = torch.as_tensor(reward, dtype=torch.float32)
        self.next_obs[idx] = torch.as_tensor(next_obs, dtype=torch.float32)
        self.not_done[idx] = 1.0 - torch.as_tensor(terminated, dtype=torch.float32)
        self.mask[idx] = torch.as_tensor(mask).bool()
        self.next_mask[idx] = torch.as_tensor(next_mask).bool()
        self.ends[idx] = torch.as_tensor(terminated if ends is None else ends).bool()
        self.cursor = (self.cursor + n) % self.capacity
        self.size = min(self.size + n, self.capacity)
        if self.returns:
            self._track_returns(idx.numpy(), np.asarray(terminated, bool),
                                np.asarray(terminated if ends is None else ends, bool),
                                np.ones(n, bool) if eligible is None else np.asarray(eligible, bool))

    def _track_returns(self, rows: np.ndarray, terminated: np.ndarray, ends: np.ndarray,
                       eligible: np.ndarray) -> None:
        self.ret_valid[torch.from_numpy(rows)] = False                     # overwritten rows lose their old return
        fresh = self.mission_length == 0
        self.mission_start[fresh] = rows[fresh]
        self.mission_eligible[fresh] = True
        self.mission_eligible &= eligible
        self.mission_length[self.mission_length >= 0] += 1
        for e in np.flatnonzero(ends):
            length = int(self.mission_length[e])
            if terminated[e] and self.mission_eligible[e] and 0 < length and length * self.streams <= self.capacity:
                mission = torch.from_numpy((self.mission_start[e] + self.streams * np.arange(length)) % self.capacity)
                rewards = self.reward[mission].double().numpy()
                ret = np.empty_like(rewards)
                acc = np.zeros(rewards.shape[1])
                for t in range(length - 1, -1, -1):                       # G_t = r_t + γ G_{t+1}, G after arrival = 0
                    acc = rewards[t] + self.gamma * acc
                    ret[t] = acc
                self.ret[mission] = torch.from_numpy(ret).float()
                self.ret_valid[mission] = True
            self.mission_length[e] = 0

    def sample(self, batch_size: int) -> tuple[torch.Tensor, ...]:
        if self.size == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        if self.n_step == 1:
            idx = torch.randint(0, self.size, (batch_size,), generator=self.generator)
            batch = tuple(getattr(self, f)[idx] for f in self.FIELDS)
        else:
            idx, batch = self._sample_n_step(batch_size)
        if self.returns:
            batch = batch + (self.ret[idx], self.ret_valid[idx])
        if self.preferences:
            batch = batch + (self.ret_preference[idx],)
        return batch

    def _sample_n_step(self, batch_size: int) -> tuple[torch.Tensor, ...]:
        lag = (self.n_step - 1) * self.streams
        if self.size <= lag:
            raise RuntimeError(f"an {self.n_step}-step sample needs more than {lag} rows, the buffer holds {self.size}")
        oldest = (self.cursor - self.size) % self.capacity
        first = (oldest + torch.randint(0, self.size - lag, (batch_size,), generator=self.generator)) % self.capacity
        reward = torch.zeros_like(self.reward[first])
        last = first.clone()
        steps = torch.ones(batch_size)
        alive = torch.ones(batch_size, dtype=torch.bool)
        for k in range(self.n_step):
            rows = (first + k * self.streams) % self.capacity
            reward += (alive.float() * self.gamma ** k).unsqueeze(1) * self.reward[rows]
            last = torch.where(alive, rows, last)
            steps = torch.where(alive, torch.full_like(steps, k + 1), steps)
            alive = alive & ~self.ends[rows]
        not_done = self.not_done[last] * self.gamma ** (steps - 1)
        return first, (self.obs[first], self.action[first], reward, self.next_obs[last], not_done, self.mask[first],
                       self.next_mask[last])

    def state_dict(self) -> dict:
        n = self.size
        data = {f: getattr(self, f)[:n].clone() for f in self.FIELDS + ("ends",) + self._return_fields()}
        state = {"data": data, "size": n, "cursor": self.cursor, "capacity": self.capacity,
                 "generator": self.generator.get_state()}
        if self.returns:
            state["missions"] = torch.from_numpy(np.stack([self.mission_start, self.mission_length,
                                                           self.mission_eligible.astype(np.int64)]))
        return state

    def _return_fields(self) -> tuple[str, ...]:
        return (("ret", "ret_valid") if self.returns else ()) + (("ret_preference",) if self.preferences else ())

    def load_state_dict(self, state: dict) -> None:
        if state["capacity"] != self.capacity:
            raise ValueError(f"replay capacity {state['capacity']} in the checkpoint, {self.capacity} configured")
        n = state["size"]
        for f in self.FIELDS + ("ends",) + self._return_fields():
            if f in state["data"]:                  # states saved before n-step returns hold no "ends"
                getattr(self, f)[:n] = state["data"][f]
        self.size, self.cursor = n, state["cursor"]
        if self.returns:
            if "missions" in state:
                missions = state["missions"].numpy()
                self.mission_start, self.mission_length = missions[0].copy(), missions[1].copy()
                if len(missions) > 2:                   # a state saved before eligibility: every mission was
                    self.mission_eligible = missions[2].astype(np.bool_)
            else:                                   # saved without returns: the missions in flight stay unknown
                self.mission_length[:] = -1
        self.generator.set_state(state["generator"])
