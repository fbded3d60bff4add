"""A morl-baselines learner's training state, saved and loaded without unpickling.

The library's own ``save``/``load`` (Envelope, GPI-LS) pickle the whole replay-buffer object and read it back
with ``torch.load(..., weights_only=False)``, which runs whatever code the file names. This module stores the same
content as tensors and plain data, written atomically, and reads it with ``torch.load(..., weights_only=True)``:

* the networks and their targets (Envelope's ``q_net``/``target_q_net``, GPI-LS's ``q_nets``/``target_q_nets``,
  each MORL/D member's actor, critics and targets) and the optimizers — the library's ``load`` copies the online
  network into the target, this keeps the target;
* the replay buffers: their filled rows (observations, actions, rewards, next observations, dones), write pointer
  and size, and for a prioritised one the leaves' priorities, from which the sum tree is rebuilt;
* the step and episode counters (``global_step`` keys the library's target updates, warm-up and update counts),
  and for MORL/D its turn, each member's step, entropy coefficient and weights (MORL/D's Pareto archive, which
  only its logging reads with the library's defaults, is not kept);
* every random generator the library draws from: Python's ``random`` (GPI-LS's weight per episode), NumPy's and
  torch's global generators (the buffer's sampling, dropout) and the agent's own ``np_random``.

What a restored run does not get back is the library's ``train()`` call in flight: it is entered again, so the run
begins a new episode with a new preference (Envelope), a new iteration whose weight support starts again from the
extrema (GPI-LS), or the next member's turn, the interrupted one cut short (MORL/D).
:mod:`uav_morl.references.baselines` says so where it resumes.
"""

import json
import os
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch

from uav_morl import UserError

FORMAT = "uav_morl baseline state 1"


class BaselineStateError(UserError, ValueError):
    """A file that is not a baseline state, or one saved for another kind of learner."""


_BUFFER_ROWS = ("obs", "next_obs", "actions", "rewards", "dones")


def _networks(agent) -> dict[str, list[torch.nn.Module]]:
    """The agent's networks by role, each a list in a fixed order."""
    if hasattr(agent, "population"):                             # MORL/D: each member's actor, critics, targets
        members = [p.wrapped for p in agent.population]
        return {name: [getattr(m, name) for m in members] for name in MEMBER_NETWORKS}
    if hasattr(agent, "q_nets"):                                  # GPI-LS: an ensemble
        return {"q": list(agent.q_nets), "target": list(agent.target_q_nets)}
    return {"q": [agent.q_net], "target": [agent.target_q_net]}


MEMBER_NETWORKS = ("actor", "qf1", "qf2", "qf1_target", "qf2_target")
MEMBER_OPTIMIZERS = ("actor_optimizer", "q_optimizer", "a_optimizer")


def _optimizers(agent) -> list[torch.optim.Optimizer]:
    if hasattr(agent, "population"):
        return [getattr(p.wrapped, name) for p in agent.population for name in MEMBER_OPTIMIZERS]
    return [agent.q_optim]


def _buffers(agent) -> list:
    if hasattr(agent, "population"):
        return [p.wrapped.buffer for p in agent.population]
    return [agent.replay_buffer]


def _buffer_state(buffer) -> dict[str, Any]:
    size = int(buffer.size)
    state = {**{name: torch.from_numpy(np.ascontiguousarray(getattr(buffer, name)[:size])) for name in _BUFFER_ROWS},
             "ptr": int(buffer.ptr), "size": size}
    if hasattr(buffer, "tree"):                                   # prioritised: the leaves' priorities
        state["priorities"] = torch.from_numpy(np.ascontiguousarray(buffer.tree.nodes[-1][:size]))
    return state


def _load_buffer(buffer, saved: dict[str, Any]) -> None:
    size = saved["size"]
    if size > buffer.max_size:
        raise BaselineStateError(f"baseline state holds {size} transitions, the buffer {buffer.max_size}")
    for name in _BUFFER_ROWS:
        getattr(buffer, name)[:size] = saved[name].numpy()
    buffer.ptr, buffer.size = saved["ptr"], size
    if hasattr(buffer, "tree"):
        for level in buffer.tree.nodes:
            level[:] = 0.0
        if size:
            buffer.tree.batch_set(np.arange(size), saved["priorities"].numpy())


def _counters(agent) -> dict[str, Any]:
    counters = {"global_step": int(agent.global_step), "num_episodes": int(getattr(agent, "num_episodes", 0))}
    if hasattr(agent, "population"):
        counters.update(iteration=int(agent.iteration), current_policy=int(agent.current_policy),
                        members=[{"global_step": int(p.wrapped.global_step), "alpha": float(p.wrapped.alpha),
                                  "log_alpha": p.wrapped.log_alpha.detach().clone(),
                                  "weights": torch.from_numpy(np.asarray(p.weights, np.float64).copy())}
                                 for p in agent.population])
    return counters


def _load_counters(agent, counters: dict[str, Any]) -> None:
    agent.global_step = counters["global_step"]
    if hasattr(agent, "num_episodes"):
        agent.num_episodes = counters["num_episodes"]
    if hasattr(agent, "population"):
        agent.iteration, agent.current_policy = counters["iteration"], counters["current_policy"]
        for p, saved in zip(agent.population, counters["members"]):
            m = p.wrapped
            m.global_step = saved["global_step"]
            with torch.no_grad():
                m.log_alpha.copy_(saved["log_alpha"])
            m.alpha = saved["alpha"]
            m.alpha_tensor = m.log_alpha.exp().detach() if m.autotune else torch.scalar_tensor(m.alpha)
            p.weights = saved["weights"].numpy().copy()
            m.set_weights(p.weights)


def state_of(agent, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The training state of ``agent`` as tensors and plain data; ``extra`` rides along (the caller's bookkeeping)."""
    numpy_state = np.random.get_state()
    return {
        "format": FORMAT,
        "kind": type(agent).__name__,
        "networks": {role: [net.state_dict() for net in nets] for role, nets in _networks(agent).items()},
        "optimizers": [optimizer.state_dict() for optimizer in _optimizers(agent)],
        "buffers": [_buffer_state(buffer) for buffer in _buffers(agent)],
        "counters": _counters(agent),
        "generators": {
            "python": json.dumps(random.getstate()),
            "numpy": {"keys": torch.from_numpy(numpy_state[1].astype(np.int64)), "position": int(numpy_state[2]),
                      "has_gauss": int(numpy_state[3]), "cached_gaussian": float(numpy_state[4])},
            "torch": torch.get_rng_state(),
            "agent": json.dumps(agent.np_random.bit_generator.state),
        },
        "extra": extra or {},
    }


def load_into(agent, state: dict[str, Any]) -> dict[str, Any]:
    """Put ``state`` (from :func:`state_of`) into a freshly built ``agent`` of the same kind; returns its ``extra``."""
    if state.get("format") != FORMAT or state.get("kind") != type(agent).__name__:
        raise BaselineStateError(f"baseline state of {state.get('kind')!r} ({state.get('format')!r}) "
                                 f"cannot be loaded into a {type(agent).__name__}")
    for role, nets in _networks(agent).items():
        saved = state["networks"][role]
        if len(saved) != len(nets):
            raise BaselineStateError(f"baseline state holds {len(saved)} {role} networks, the agent "
                                     f"{len(nets)}")
        for net, weights in zip(nets, saved):
            net.load_state_dict(weights)
    for optimizer, saved in zip(_optimizers(agent), state["optimizers"], strict=True):
        optimizer.load_state_dict(saved)
    for buffer, saved in zip(_buffers(agent), state["buffers"], strict=True):
        _load_buffer(buffer, saved)
    _load_counters(agent, state["counters"])
    generators = state["generators"]
    python = json.loads(generators["python"])
    random.setstate((python[0], tuple(python[1]), python[2]))
    numpy = generators["numpy"]
    np.random.set_state(("MT19937", numpy["keys"].numpy().astype(np.uint32), numpy["position"], numpy["has_gauss"],
                         numpy["cached_gaussian"]))
    torch.set_rng_state(generators["torch"])
    agent.np_random.bit_generator.state = json.loads(generators["agent"])
    return state["extra"]


def save(path: str | Path, agent, extra: dict[str, Any] | None = None) -> None:
    """Write the state of ``agent`` to ``path``, atomically (a killed run never leaves half a file)."""
    path = Path(path)
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    torch.save(state_of(agent, extra), partial)
    os.replace(partial, path)


def load(path: str | Path, agent) -> dict[str, Any]:
    """Load the state at ``path`` into ``agent``; returns the ``extra`` saved with it."""
    try:
        state = torch.load(Path(path), map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise
    except Exception as err:          # torch raises several types for corrupt or unsafe files
        raise BaselineStateError(f"{path}: not a readable baseline state ({type(err).__name__})") from None
    return load_into(agent, state)
