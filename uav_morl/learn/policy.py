"""A trained MOSAC actor as a policy: ``act(obs, mask, preference)``, greedy or stochastic.

This is what evaluation, the comparison and the policy server hold: it loads a checkpoint with
``weights_only=True``, checks it against the scenario, and needs nothing of the trainer. With ``homing`` it flies
the shortest route to p_F once every buffer is empty (:mod:`uav_morl.sim.homing`, not in the paper).
"""

from pathlib import Path

import numpy as np
import torch

from uav_morl.learn import checkpoint
from uav_morl.learn.mosac import MASKED_LOGIT, masked_policy
from uav_morl.learn.networks import Actor
from uav_morl.scenario import Scenario
from uav_morl.sim.homing import homing_mask


class MosacPolicy:
    def __init__(self, actor: Actor, meta: dict, greedy: bool = True, seed: int = 0, homing: bool = False):
        self.actor = actor.eval()
        self.meta = meta
        self.greedy = greedy
        self.homing = homing
        self.generator = torch.Generator().manual_seed(seed)

    @classmethod
    def load(cls, path: str | Path, scenario: Scenario | None = None, greedy: bool = True,
             seed: int = 0, homing: bool = False) -> "MosacPolicy":
        """Load ``path``; with ``scenario``, refuse a checkpoint made for another one (naming what differs)."""
        payload = checkpoint.load(path)
        meta = payload.get("meta")
        if not isinstance(meta, dict) or "actor" not in payload:
            raise checkpoint.CheckpointError(f"{path}: not a uav_morl policy checkpoint (no 'meta'/'actor' entries)")
        checkpoint.check_metadata(meta, path)
        if scenario is not None:
            checkpoint.check_compatible(meta, scenario, path)
        if meta.get("serving_points", False):
            raise checkpoint.CheckpointError(f"{path}: its actor reads the devices' serving points (serving_points: true), an input "
                             f"these networks do not have")
        obs_dim = len(meta["observation_layout"])
        actor = Actor(obs_dim, meta["num_objectives"], meta["num_actions"], meta["hidden"],
                      meta.get("device_order", "fixed"), encoder=meta.get("encoder", "mlp"))
        checkpoint.load_state(actor, payload["actor"], path)
        return cls(actor, meta, greedy, seed, homing)

    def with_mode(self, greedy: bool) -> "MosacPolicy":
        """The same actor, greedy or stochastic (no second load)."""
        return MosacPolicy(self.actor, self.meta, greedy, seed=int(self.generator.initial_seed()), homing=self.homing)

    @torch.no_grad()
    def act_batch(self, obs: np.ndarray, mask: np.ndarray, preference: np.ndarray) -> np.ndarray:
        if self.homing:
            mask = homing_mask(obs, mask)
        logits = self.actor(torch.as_tensor(obs, dtype=torch.float32),
                            torch.as_tensor(preference, dtype=torch.float32))
        valid = torch.as_tensor(mask).bool()
        if self.greedy:
            return logits.masked_fill(~valid, MASKED_LOGIT).argmax(dim=-1).numpy()
        pi, _ = masked_policy(logits, valid)
        return torch.multinomial(pi, 1, generator=self.generator).squeeze(-1).numpy()

    def act(self, obs: np.ndarray, mask: np.ndarray, preference) -> int:
        """One decision for one observation (the policy server's call)."""
        return int(self.act_batch(np.asarray(obs)[None], np.asarray(mask)[None],
                                  np.asarray(preference, dtype=np.float32)[None])[0])
