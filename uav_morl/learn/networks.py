"""The function approximators: the actor π(·|s, w) and the twin critics Q(s, w) ∈ R^{M×|A|}.

Both take the observation concatenated with the preference. The twin critics are one module with stacked
weights, evaluated by a batched matrix product (``torch.bmm``): one kernel per layer for both critics
instead of two, and one optimizer and one Polyak update over three tensors instead of six.

Initial weights are drawn from a ``torch.Generator`` passed in (never torch's global one), layer by layer in the
order the modules are built, with ``nn.Linear``'s default rule: U(−1/√fan_in, 1/√fan_in) for weights and biases.
"""

import math

import torch
from torch import nn

UAV_FEATURES, DEVICE_FEATURES = 4, 6          # the observation's layout (uav_morl.sim.observation)
DEVICE_ORDERS = ("fixed", "nearest")
ENCODERS = ("mlp", "set", "pooled")
"""``mlp``: the paper's networks on the observation's fixed layout; ``set`` (attention) and ``pooled`` (a deep set):
the set functions of :mod:`uav_morl.learn.set_encoder`, for any number of devices."""


DISTANCE, DATA_LEFT = 2, 3
"""Entries of a device block: its distance (≥ h / L > 0 for a device, 0 in the zero block of an absent one, a mission
of fewer devices than its batch's widest) and the data left in its buffer."""


def device_tokens(obs: torch.Tensor) -> torch.Tensor:
    """The observation's device blocks, (…, K, 6)."""
    k = (obs.shape[-1] - UAV_FEATURES) // DEVICE_FEATURES
    return obs[..., UAV_FEATURES:].reshape(*obs.shape[:-1], k, DEVICE_FEATURES)


def network_input(obs: torch.Tensor, device_order: str) -> torch.Tensor:
    """What the MLPs read: the observation, its devices nearest first with ``device_order: nearest``."""
    return nearest_first(obs) if device_order == "nearest" else obs


def nearest_first(obs: torch.Tensor) -> torch.Tensor:
    """The observation with its device blocks reordered: devices with data left, nearest first, then the empty ones.

    The MDP does not change when the devices are renumbered, so a value or a policy may as well be a function of
    the devices as a set. Sorting the blocks makes the networks exactly invariant to the devices' numbering
    (``device_order: nearest``; not in the paper) without changing the 2 × 256 MLPs: the 720 numberings of six
    devices become one, instead of each having to be learnt from the placements seen in training. The observation
    itself (and every topic and bag) keeps the fixed order of DESIGN §2.
    """
    devices = device_tokens(obs)
    key = devices[..., DISTANCE] + 10.0 * (devices[..., DATA_LEFT] <= 0)       # distance; empty devices after all
    order = key.argsort(dim=-1, stable=True).unsqueeze(-1).expand_as(devices)
    return torch.cat([obs[..., :UAV_FEATURES], devices.gather(-2, order).flatten(-2)], dim=-1)


def _check_order(device_order: str) -> None:
    if device_order not in DEVICE_ORDERS:
        raise ValueError(f"device_order must be one of {DEVICE_ORDERS}, got {device_order!r}")


def _check_encoder(encoder: str) -> None:
    if encoder not in ENCODERS:
        raise ValueError(f"encoder must be one of {ENCODERS}, got {encoder!r}")


def _generator(generator: torch.Generator | None) -> torch.Generator:
    """The generator initial weights are drawn from: ``generator``, or one seeded with 0."""
    return generator if generator is not None else torch.Generator().manual_seed(0)


def linear(in_features: int, out_features: int, generator: torch.Generator) -> nn.Linear:
    """``nn.Linear(in_features, out_features)`` with its default initialisation drawn from ``generator``: the
    weight by ``kaiming_uniform_(a=√5)``, then the bias from U(−1/√in, 1/√in) (``nn.Linear.reset_parameters``)."""
    layer = nn.utils.skip_init(nn.Linear, in_features, out_features)
    nn.init.kaiming_uniform_(layer.weight, a=math.sqrt(5), generator=generator)
    bound = 1 / math.sqrt(in_features)
    nn.init.uniform_(layer.bias, -bound, bound, generator=generator)
    return layer


class EnsembleLinear(nn.Module):
    """``members`` independent affine maps applied to a (members, batch, in) tensor."""

    def __init__(self, members: int, in_features: int, out_features: int, generator: torch.Generator | None = None):
        super().__init__()
        generator = _generator(generator)
        self.weight = nn.Parameter(torch.empty(members, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(members, 1, out_features))
        bound = 1.0 / math.sqrt(in_features)   # nn.Linear's default initialisation, member by member
        nn.init.uniform_(self.weight, -bound, bound, generator=generator)
        nn.init.uniform_(self.bias, -bound, bound, generator=generator)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        # the product, then the bias: compiled, the bias add fuses into the next elementwise kernel (ReLU, layer
        # norm); baddbmm would first copy the broadcast bias into the output (7 % of a float32 update at batch 256)
        return torch.bmm(x, self.weight) + self.bias


def mlp(in_features: int, hidden: list[int], out_features: int,
        generator: torch.Generator | None = None) -> nn.Sequential:
    generator = _generator(generator)
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [linear(in_features, width, generator), nn.ReLU()]
        in_features = width
    layers.append(linear(in_features, out_features, generator))
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Logits l(s, w) over the actions; masking and the temperature are applied by the caller."""

    def __init__(self, obs_dim: int, num_objectives: int, num_actions: int, hidden: list[int],
                 device_order: str = "fixed", generator: torch.Generator | None = None, encoder: str = "mlp"):
        super().__init__()
        _check_order(device_order)
        _check_encoder(encoder)
        self.device_order, self.encoder = device_order, encoder
        if encoder != "mlp":
            from uav_morl.learn.set_encoder import set_function
            self.net = set_function(encoder)(num_objectives, num_actions, hidden, generator=generator)
        else:
            self.net = mlp(obs_dim + num_objectives, hidden, num_actions, generator)

    def forward(self, obs: torch.Tensor, preference: torch.Tensor) -> torch.Tensor:
        if self.encoder != "mlp":
            return self.net(obs, preference).float()
        obs = network_input(obs, self.device_order)
        return self.net(torch.cat([obs, preference], dim=-1)).float()   # float32 under bf16 autocast too


class EnsembleLayerNorm(nn.Module):
    """Layer normalisation over the features of each member, with a gain and a bias per member."""

    def __init__(self, members: int, features: int):
        super().__init__()
        self.weight = nn.Parameter(torch.ones(members, 1, features))
        self.bias = nn.Parameter(torch.zeros(members, 1, features))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.addcmul(self.bias, nn.functional.layer_norm(x, x.shape[-1:]), self.weight)


class TwinCritic(nn.Module):
    """Two vector critics, Q_k(s, ·, w) for k = 1, 2, as a (2, batch, M, |A|) tensor.

    With ``layer_norm`` every hidden layer is normalised before its ReLU. Bootstrapped critics with a discount
    close to 1 drift upwards once their targets feed on their own errors; layer normalisation bounds the
    features the output layer sees and is the usual remedy (Ball et al. 2023, RLPD; Nauman et al. 2024, BRO).
    """

    def __init__(self, obs_dim: int, num_objectives: int, num_actions: int, hidden: list[int],
                 layer_norm: bool = False, device_order: str = "fixed", generator: torch.Generator | None = None,
                 encoder: str = "mlp"):
        super().__init__()
        _check_order(device_order)
        _check_encoder(encoder)
        generator = _generator(generator)
        self.device_order, self.encoder = device_order, encoder
        self.num_objectives, self.num_actions = num_objectives, num_actions
        if encoder != "mlp":                # two set functions, one a critic (no stacked layers to share)
            if layer_norm:
                raise ValueError(f"layer_norm applies to the mlp critics only; encoder {encoder!r} has none")
            from uav_morl.learn.set_encoder import set_function
            self.members = nn.ModuleList(set_function(encoder)(num_objectives, num_objectives * num_actions, hidden,
                                                               generator=generator) for _ in range(2))
            return
        sizes = [obs_dim + num_objectives] + list(hidden)
        self.hidden = nn.ModuleList(EnsembleLinear(2, a, b, generator) for a, b in zip(sizes[:-1], sizes[1:]))
        self.norms = nn.ModuleList(EnsembleLayerNorm(2, b) for b in sizes[1:]) if layer_norm else None
        self.out = EnsembleLinear(2, sizes[-1], num_objectives * num_actions, generator)

    def forward(self, obs: torch.Tensor, preference: torch.Tensor) -> torch.Tensor:
        if self.encoder != "mlp":
            q = torch.stack([member(obs, preference) for member in self.members]).float()
            return q.view(2, q.shape[1], self.num_objectives, self.num_actions)
        obs = network_input(obs, self.device_order)
        x = torch.cat([obs, preference], dim=-1).expand(2, -1, -1)
        for i, layer in enumerate(self.hidden):
            x = layer(x)
            if self.norms is not None:
                x = self.norms[i](x)
            x = torch.relu(x)
        q = self.out(x).float()                                               # float32 under bf16 autocast too
        return q.view(2, q.shape[1], self.num_objectives, self.num_actions)
