"""A set encoder for the actor and the critics: the devices as a set of tokens, attention, pooling (not in the paper).

The observation (DESIGN §2, :mod:`uav_morl.sim.observation`) is the UAV's 4 numbers and one block of 6 numbers per
device. Here each device block is a token, and the UAV's numbers with the preference w form one more token. The
tokens pass through ``layers`` blocks of multi-head self-attention and a feed-forward map, each with a residual
connection and layer normalisation, without positional encoding; the UAV token's output and the element-wise
maximum of the device tokens' outputs are then read by an MLP. So the encoder is a function of the devices as a
set — renumbering them changes nothing, by construction — and of any number of them: a batch may mix missions
of different K, their missing devices marked absent (``present``), which attention ignores and pooling skips.

MOSAC-ATT (arXiv 2601.14092) tokenises the same way and max-pools over devices; this encoder is written from that
description (its code is not public).

Every weight is drawn from the ``torch.Generator`` handed in, with ``nn.Linear``'s default rule (as
:mod:`uav_morl.learn.networks`), never from torch's global generator.
"""

import math

import torch
from torch import nn

from uav_morl.learn.networks import DEVICE_FEATURES, DISTANCE, UAV_FEATURES, device_tokens, linear


def present_devices(obs: torch.Tensor) -> torch.Tensor:
    """(…, K) bool: the devices of the observation, by their distance entry."""
    return device_tokens(obs)[..., DISTANCE] > 0


def set_function(encoder: str) -> type:
    """The class of an ``encoder`` other than the fixed-layout ``mlp``."""
    return {"set": SetEncoder, "pooled": PooledDevices}[encoder]


class AttentionBlock(nn.Module):
    """Multi-head self-attention then a feed-forward map, each added to its input and layer-normalised."""

    def __init__(self, width: int, heads: int, generator: torch.Generator):
        super().__init__()
        if width % heads:
            raise ValueError(f"set encoder: width {width} is not a multiple of heads {heads}")
        self.heads = heads
        self.qkv = linear(width, 3 * width, generator)
        self.mix = linear(width, width, generator)
        self.ff1, self.ff2 = linear(width, 2 * width, generator), linear(2 * width, width, generator)
        self.norm1, self.norm2 = nn.LayerNorm(width), nn.LayerNorm(width)

    def forward(self, x: torch.Tensor, absent: torch.Tensor | None) -> torch.Tensor:
        *lead, tokens, width = x.shape
        q, k, v = self.qkv(x).view(*lead, tokens, 3, self.heads, width // self.heads).unbind(-3)
        q, k, v = (t.transpose(-3, -2) for t in (q, k, v))                       # (…, heads, tokens, d)
        scores = q @ k.transpose(-1, -2) / math.sqrt(width // self.heads)
        if absent is not None:                                                    # absent tokens are not heard
            scores = scores.masked_fill(absent[..., None, None, :], float("-inf"))
        heard = (scores.softmax(-1) @ v).transpose(-3, -2).reshape(*lead, tokens, width)
        x = self.norm1(x + self.mix(heard))
        return self.norm2(x + self.ff2(torch.relu(self.ff1(x))))


class SetEncoder(nn.Module):
    """(obs, w[, present]) → ``out_features`` numbers, invariant to the order of the devices."""

    def __init__(self, num_objectives: int, out_features: int, hidden: list[int], width: int = 64, heads: int = 4,
                 layers: int = 2, generator: torch.Generator | None = None):
        super().__init__()
        generator = generator if generator is not None else torch.Generator().manual_seed(0)
        self.uav = linear(UAV_FEATURES + num_objectives, width, generator)
        self.device = linear(DEVICE_FEATURES, width, generator)
        self.blocks = nn.ModuleList(AttentionBlock(width, heads, generator) for _ in range(layers))
        sizes = [2 * width] + list(hidden)
        self.head = nn.ModuleList(linear(a, b, generator) for a, b in zip(sizes[:-1], sizes[1:]))
        self.out = linear(sizes[-1], out_features, generator)

    def forward(self, obs: torch.Tensor, preference: torch.Tensor,
                present: torch.Tensor | None = None) -> torch.Tensor:
        present = present_devices(obs) if present is None else present
        uav = self.uav(torch.cat([obs[..., :UAV_FEATURES], preference], dim=-1)).unsqueeze(-2)
        x = torch.cat([uav, self.device(device_tokens(obs))], dim=-2)             # the UAV token first
        absent = torch.cat([torch.zeros_like(present[..., :1]), ~present], dim=-1)
        for block in self.blocks:
            x = block(x, absent)
        pooled = x[..., 1:, :].masked_fill(~present[..., None], float("-inf")).amax(dim=-2)
        pooled = torch.where(torch.isfinite(pooled), pooled, torch.zeros_like(pooled))   # a mission of no device
        y = torch.cat([x[..., 0, :], pooled], dim=-1)
        for layer in self.head:
            y = torch.relu(layer(y))
        return self.out(y)


class PooledDevices(nn.Module):
    """A cheaper set function: each device's block with the UAV's numbers and w through one MLP (φ), max- and
    mean-pooled over the present devices, then read with the UAV's numbers and w by the head (ρ). No attention:
    devices see each other only through the pools."""

    def __init__(self, num_objectives: int, out_features: int, hidden: list[int], width: int = 64,
                 generator: torch.Generator | None = None):
        super().__init__()
        generator = generator if generator is not None else torch.Generator().manual_seed(0)
        context = UAV_FEATURES + num_objectives
        self.phi = nn.ModuleList([linear(DEVICE_FEATURES + context, width, generator), linear(width, width, generator)])
        sizes = [2 * width + context] + list(hidden)
        self.head = nn.ModuleList(linear(a, b, generator) for a, b in zip(sizes[:-1], sizes[1:]))
        self.out = linear(sizes[-1], out_features, generator)

    def forward(self, obs: torch.Tensor, preference: torch.Tensor,
                present: torch.Tensor | None = None) -> torch.Tensor:
        present = present_devices(obs) if present is None else present
        context = torch.cat([obs[..., :UAV_FEATURES], preference], dim=-1)
        devices = device_tokens(obs)
        first = self.phi[0]
        # φ's first layer on [device block, context] is W_device·block + (W_context·context + b): the context's
        # share is computed once per observation and broadcast over its devices, not concatenated to each
        shared = nn.functional.linear(context, first.weight[:, DEVICE_FEATURES:], first.bias)
        if obs.dim() == 2 and not (torch.jit.is_tracing() or torch.onnx.is_in_onnx_export()
                                   or torch.compiler.is_compiling()):     # no data-dependent shapes there
            peak, mean = self._pools_of_present(devices, shared, present)
        else:
            peak, mean = self._pools_padded(devices, shared, present)
        y = torch.cat([peak, mean, context], dim=-1)
        for layer in self.head:
            y = torch.relu(layer(y))
        return self.out(y)

    def _pools_padded(self, devices, shared, present):
        """φ over every device slot, absent ones included, their features then zeroed (what an export traces)."""
        first, second = self.phi
        x = torch.relu(torch.matmul(devices, first.weight[:, :DEVICE_FEATURES].t()) + shared.unsqueeze(-2))
        x = torch.relu(second(x))
        weight = present[..., None].to(x.dtype)
        x = x * weight                                          # absent devices' features 0 (ReLU features are ≥ 0)
        return x.amax(dim=-2), x.sum(-2) / weight.sum(-2).clamp(min=1.0)

    def _pools_of_present(self, devices, shared, present):
        """φ over the present devices only, gathered into one list: the same pools as :meth:`_pools_padded` (an
        observation without devices pools to 0, as its zeroed slots do), at the cost of the devices there are —
        a family's batch pads K = 1..16 to 16, so about half its slots are absent."""
        first, second = self.phi
        row, slot = present.nonzero(as_tuple=True)
        # index_select, not shared[row]: indexing's backward accumulates with atomics across threads, so its sums
        # (and a resumed run) would differ in the last bit; index_select's backward adds in order
        x = torch.relu(devices[row, slot] @ first.weight[:, :DEVICE_FEATURES].t() + shared.index_select(0, row))
        x = torch.relu(second(x))
        pooled = x.new_zeros(len(present), x.shape[-1])
        peak = pooled.scatter_reduce(0, row[:, None].expand_as(x), x, "amax", include_self=True)
        total = pooled.index_add(0, row, x)
        count = present.sum(-1, keepdim=True).clamp(min=1).to(x.dtype)
        return peak, total / count
