"""A preallocated replay buffer of transitions (s, a, r, s', mask, mask', done), stored as torch tensors.

Masks are stored for both states: the actor's loss needs π(·|s, w) over the valid actions of s, the critic
target needs π(·|s', w) over those of s'. ``not_done`` is 0 only for a true termination (arrival); a truncated
episode still bootstraps. Sampling uses the buffer's own ``torch.Generator``, so a resumed run draws the same
batches.
"""

import torch


class ReplayBuffer:
    FIELDS = ("obs", "action", "reward", "next_obs", "not_done", "mask", "next_mask")

    def __init__(self, capacity: int, obs_dim: int, num_actions: int, num_objectives: int = 2, seed: int = 0):
        if capacity <= 0:
            raise ValueError(f"replay capacity must be positive, got {capacity}")
        self.capacity = int(capacity)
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

    def add(self, obs, action, reward, next_obs, terminated, mask, next_mask) -> None:
        """Append a batch of transitions (numpy arrays or tensors with a leading batch axis)."""
        n = len(action)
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

    def sample(self, batch_size: int) -> tuple[torch.Tensor, ...]:
        if self.size == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        idx = torch.randint(0, self.size, (batch_size,), generator=self.generator)
        return tuple(getattr(self, f)[idx] for f in self.FIELDS)

    def state_dict(self) -> dict:
        n = self.size
        data = {f: getattr(self, f)[:n].clone() for f in self.FIELDS}
        return {"data": data, "size": n, "cursor": self.cursor, "capacity": self.capacity,
                "generator": self.generator.get_state()}

    def load_state_dict(self, state: dict) -> None:
        if state["capacity"] != self.capacity:
            raise ValueError(f"replay capacity {state['capacity']} in the checkpoint, {self.capacity} configured")
        n = state["size"]
        for f in self.FIELDS:
            getattr(self, f)[:n] = state["data"][f]
        self.size, self.cursor = n, state["cursor"]
        self.generator.set_state(state["generator"])
