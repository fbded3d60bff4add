"""A preallocated replay buffer of transitions (s, a, r, s', mask, mask', done), stored as torch tensors.

Masks are stored for both states: the actor's loss needs π(·|s, w) over the valid actions of s, the critic
target needs π(·|s', w) over those of s'. ``not_done`` is 0 only for a true termination (arrival); a truncated
episode still bootstraps. Sampling uses the buffer's own ``torch.Generator``, so a resumed run draws the same
batches; a sample is a :class:`Batch`.

**Returns-to-go** (``returns=True``, for self-imitation; not in the paper): the trainer adds one row per parallel
scenario (*stream*) per step, always in the same order, so the next transition of the scenario in row i is row
i + ``streams``. When a stream's mission arrives, every row of it gets its discounted vector return-to-go
G_t = Σ_k γ^k r_{t+k} and is marked valid; a sample then also carries ``ret`` and ``ret_valid``. Rows of a
mission still in flight, or cut by the step cap (its tail unknown), stay invalid. ``add``'s ``eligible`` (per row)
restricts the returns to chosen missions: a mission any of whose rows was added as not eligible stays invalid
(the trainer's ``self_imitation_source: planned``).
"""

from typing import NamedTuple

import numpy as np
import torch


class Batch(NamedTuple):
    """B transitions, each field with a leading batch axis (what :meth:`ReplayBuffer.sample` returns)."""

    obs: torch.Tensor                      #: s, (B, D)
    action: torch.Tensor                   #: a, (B,) int64
    reward: torch.Tensor                   #: r, (B, M) vector rewards
    next_obs: torch.Tensor                 #: s', (B, D)
    not_done: torch.Tensor                 #: (B,) 0 after an arrival (no bootstrap), else 1
    mask: torch.Tensor                     #: (B, |A|) bool, the valid actions in s
    next_mask: torch.Tensor                #: (B, |A|) bool, the valid actions in s'
    ret: torch.Tensor | None = None        #: (B, M) the mission's return-to-go G from s (self-imitation)
    ret_valid: torch.Tensor | None = None  #: (B,) bool, G is known (the mission arrived)

    def repeat(self, j: int) -> "Batch":
        """Each row ``j`` times in a row (row i becomes rows i·j … i·j + j − 1), as eq. (19)–(24) pair each
        transition with J preferences."""
        return Batch(*(None if t is None else t.repeat_interleave(j, dim=0) for t in self))


class ReplayBuffer:
    FIELDS = Batch._fields[:7]        # what every row holds; ret, ret_valid with returns=True

    def __init__(self, capacity: int, obs_dim: int, num_actions: int, num_objectives: int = 2, seed: int = 0,
                 gamma: float = 1.0, streams: int = 1, returns: bool = False):
        if capacity <= 0:
            raise ValueError(f"replay capacity must be positive, got {capacity}")
        if streams < 1:
            raise ValueError(f"streams must be at least 1, got {streams}")
        self.capacity = int(capacity)
        self.gamma, self.streams = float(gamma), int(streams)
        self.returns = bool(returns)
        if self.returns:
            self.ret = torch.zeros(capacity, num_objectives)
            self.ret_valid = torch.zeros(capacity, dtype=torch.bool)
            self.mission_start = np.zeros(self.streams, np.int64)     # first row of each stream's mission in flight
            self.mission_length = np.zeros(self.streams, np.int64)    # its rows so far; −1: began before a resume
                                                                      # that knew nothing of it (never valid)
            self.mission_eligible = np.ones(self.streams, np.bool_)   # every row of it added as eligible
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

    def add(self, obs, action, reward, next_obs, terminated, mask, next_mask, ends=None, eligible=None) -> None:
        """Append a batch of transitions (numpy arrays or tensors with a leading batch axis).

        Returns-to-go only: ``ends`` marks rows after which their mission does not go on (terminated or truncated;
        default ``terminated``), ``eligible`` rows whose mission may get its returns (default all), and every call
        must add one row per stream, in the same stream order.
        """
        n = len(action)
        if self.returns and n != self.streams:
            raise ValueError(f"with returns-to-go each add must hold one row per stream ({self.streams}), got {n} rows")
        idx = (torch.arange(n) + self.cursor) % self.capacity
        self.obs[idx] = torch.as_tensor(obs, dtype=torch.float32)
        self.action[idx] = torch.as_tensor(action, dtype=torch.int64)
        self.reward[idx] = torch.as_tensor(reward, dtype=torch.float32)
        self.next_obs[idx] = torch.as_tensor(next_obs, dtype=torch.float32)
        self.not_done[idx] = 1.0 - torch.as_tensor(terminated, dtype=torch.float32)
        self.mask[idx] = torch.as_tensor(mask).bool()
        self.next_mask[idx] = torch.as_tensor(next_mask).bool()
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

    def sample(self, batch_size: int) -> Batch:
        if self.size == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        idx = torch.randint(0, self.size, (batch_size,), generator=self.generator)
        batch = Batch(*(getattr(self, f)[idx] for f in self.FIELDS))
        if self.returns:
            batch = batch._replace(ret=self.ret[idx], ret_valid=self.ret_valid[idx])
        return batch

    def state_dict(self) -> dict:
        n = self.size
        data = {f: getattr(self, f)[:n].clone() for f in self.FIELDS + self._return_fields()}
        state = {"data": data, "size": n, "cursor": self.cursor, "capacity": self.capacity,
                 "generator": self.generator.get_state()}
        if self.returns:
            state["missions"] = torch.from_numpy(np.stack([self.mission_start, self.mission_length,
                                                           self.mission_eligible.astype(np.int64)]))
        return state

    def _return_fields(self) -> tuple[str, ...]:
        return ("ret", "ret_valid") if self.returns else ()

    def load_state_dict(self, state: dict) -> None:
        if state["capacity"] != self.capacity:
            raise ValueError(f"replay capacity {state['capacity']} in the checkpoint, {self.capacity} configured")
        n = state["size"]
        for f in self.FIELDS + self._return_fields():
            if f in state["data"]:                  # a state saved without returns holds no "ret"
                getattr(self, f)[:n] = state["data"][f]
        self.size, self.cursor = n, state["cursor"]
        if self.returns:
            if "missions" in state:
                missions = state["missions"].numpy()
                self.mission_start, self.mission_length = missions[0].copy(), missions[1].copy()
                if len(missions) > 2:                   # without a third row every mission is eligible
                    self.mission_eligible = missions[2].astype(np.bool_)
            else:                                   # saved without returns: the missions in flight stay unknown
                self.mission_length[:] = -1
        self.generator.set_state(state["generator"])
