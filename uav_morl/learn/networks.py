"""The function approximators: the actor π(·|s, w) and the twin critics Q(s, w) ∈ R^{M×|A|}.

Both take the observation concatenated with the preference. The twin critics are one module with stacked
weights, evaluated by a batched matrix product (``torch.baddbmm``): one kernel per layer for both critics
instead of two, and one optimizer and one Polyak update over three tensors instead of six.
"""

import math

import torch
from torch import nn

UAV_FEATURES, DEVICE_FEATURES = 4, 6          # the observation's layout (uav_morl.sim.observation)
SERVING_FEATURES = 2                          # ServingOffsets' per device
DEVICE_ORDERS = ("fixed", "nearest")


class ServingOffsets(nn.Module):
    """Per device, where its serving point lies from the UAV, read from the city map the UAV carries.

    The observation says where each device is and what its SNR is now, not where the UAV would see it in LoS: in a
    street between tall buildings that is one of a few lattice points, and a policy that has to find it by trying
    hovers and wanders there (session 12: ≈ 13 slots per mission at w = (1, 0) near a device with data left and
    nothing collected). The serving point — the LoS lattice point nearest to the device, where the planner hovers
    (:mod:`uav_morl.sim.serving`) — depends on the device's cell and the city only, so it is a table lookup: the
    device's position is recovered from the observation (p_n = p_F − d·L, p^k = p_n − d^k·L), its cell is looked
    up, and (serving point − p_n)/L joins the device's block (``serving_points: true``; not in the paper). The
    observation itself, the topics and the bags keep DESIGN §2's layout. Everything the lookup needs is a buffer, so
    a checkpoint carries its map. Measured (seeds 3 and 4, README): less idling near devices, the data end level.
    """

    def __init__(self, table: torch.Tensor, geometry: torch.Tensor):
        super().__init__()
        self.register_buffer("table", torch.as_tensor(table, dtype=torch.float32).nan_to_num(0.0))   # (nx, ny, 2)
        self.register_buffer("geometry", torch.as_tensor(geometry, dtype=torch.float32))  # p_F x, y; L; cell

    @classmethod
    def for_world(cls, world) -> "ServingOffsets":
        """The lookup for a scenario's city (:func:`uav_morl.sim.serving.serving_table`, ≈ 1 s)."""
        from uav_morl.sim.city import CELL
        from uav_morl.sim.serving import serving_table
        s = world.scenario
        x, y = s.destination[0], s.destination[1]
        return cls(torch.from_numpy(serving_table(world)),
                   torch.tensor([x, y, s.length_scale, CELL], dtype=torch.float32))

    @classmethod
    def like(cls, state: dict, prefix: str = "serving.") -> "ServingOffsets":
        """An empty one shaped as in a saved state dict (its values come with ``load_state_dict``)."""
        return cls(torch.zeros_like(state[prefix + "table"]), torch.zeros_like(state[prefix + "geometry"]))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        k = (obs.shape[-1] - UAV_FEATURES) // DEVICE_FEATURES
        devices = obs[..., UAV_FEATURES:].reshape(*obs.shape[:-1], k, DEVICE_FEATURES)
        destination, scale, cell = self.geometry[:2], self.geometry[2], self.geometry[3]
        uav = destination - obs[..., 2:4] * scale                                 # p_n
        where = uav.unsqueeze(-2) - devices[..., 0:2] * scale                     # p^k, (..., K, 2)
        nx, ny = self.table.shape[0], self.table.shape[1]
        ix = torch.div(where[..., 0], cell, rounding_mode="floor").long().clamp(0, nx - 1)
        iy = torch.div(where[..., 1], cell, rounding_mode="floor").long().clamp(0, ny - 1)
        offset = (self.table[ix, iy] - uav.unsqueeze(-2)) / scale                 # (..., K, 2)
        return torch.cat([obs[..., :UAV_FEATURES], torch.cat([devices, offset], dim=-1).flatten(-2)], dim=-1)


def network_input(obs: torch.Tensor, device_order: str, serving: "ServingOffsets | None") -> torch.Tensor:
    """What the MLPs read: the observation, with the serving offsets, devices nearest first, as configured."""
    features = DEVICE_FEATURES
    if serving is not None:
        obs, features = serving(obs), DEVICE_FEATURES + SERVING_FEATURES
    return nearest_first(obs, features) if device_order == "nearest" else obs


def nearest_first(obs: torch.Tensor, features: int = DEVICE_FEATURES) -> torch.Tensor:
    """The observation with its device blocks reordered: devices with data left, nearest first, then the empty ones.

    The MDP does not change when the devices are renumbered, so a value or a policy may as well be a function of
    the devices as a set. Sorting the blocks makes the networks exactly invariant to the devices' numbering
    (``device_order: nearest``; not in the paper) without changing the 2 × 256 MLPs: the 720 numberings of six
    devices become one, instead of each having to be learnt from the placements seen in training. The observation
    itself (and every topic and bag) keeps the fixed order of DESIGN §2.
    """
    k = (obs.shape[-1] - UAV_FEATURES) // features
    devices = obs[..., UAV_FEATURES:].reshape(*obs.shape[:-1], k, features)
    key = devices[..., 2] + 10.0 * (devices[..., 3] <= 0)       # distance; empty devices after all others
    order = key.argsort(dim=-1, stable=True).unsqueeze(-1).expand_as(devices)
    return torch.cat([obs[..., :UAV_FEATURES], devices.gather(-2, order).flatten(-2)], dim=-1)


def _input_features(obs_dim: int, serving: ServingOffsets | None) -> int:
    k = (obs_dim - UAV_FEATURES) // DEVICE_FEATURES
    return obs_dim + (SERVING_FEATURES * k if serving is not None else 0)


def _check_order(device_order: str) -> None:
    if device_order not in DEVICE_ORDERS:
        raise ValueError(f"device_order must be one of {DEVICE_ORDERS}, got {device_order!r}")


class EnsembleLinear(nn.Module):
    """``members`` independent affine maps applied to a (members, batch, in) tensor."""

    def __init__(self, members: int, in_features: int, out_features: int):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(members, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(members, 1, out_features))
        bound = 1.0 / math.sqrt(in_features)   # nn.Linear's default initialisation, member by member
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


def mlp(in_features: int, hidden: list[int], out_features: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_features, width), nn.ReLU()]
        in_features = width
    layers.append(nn.Linear(in_features, out_features))
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Logits l(s, w) over the actions; masking and the temperature are applied by the caller."""

    def __init__(self, obs_dim: int, num_objectives: int, num_actions: int, hidden: list[int],
                 device_order: str = "fixed", serving: ServingOffsets | None = None):
        super().__init__()
        _check_order(device_order)
        self.device_order = device_order
        self.serving = serving
        self.net = mlp(_input_features(obs_dim, serving) + num_objectives, hidden, num_actions)

    def forward(self, obs: torch.Tensor, preference: torch.Tensor) -> torch.Tensor:
        obs = network_input(obs, self.device_order, self.serving)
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
                 layer_norm: bool = False, device_order: str = "fixed", serving: ServingOffsets | None = None):
        super().__init__()
        _check_order(device_order)
        self.device_order = device_order
        self.serving = serving
        self.num_objectives, self.num_actions = num_objectives, num_actions
        sizes = [_input_features(obs_dim, serving) + num_objectives] + list(hidden)
        self.hidden = nn.ModuleList(EnsembleLinear(2, a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        self.norms = nn.ModuleList(EnsembleLayerNorm(2, b) for b in sizes[1:]) if layer_norm else None
        self.out = EnsembleLinear(2, sizes[-1], num_objectives * num_actions)

    def forward(self, obs: torch.Tensor, preference: torch.Tensor) -> torch.Tensor:
        obs = network_input(obs, self.device_order, self.serving)
        x = torch.cat([obs, preference], dim=-1).expand(2, -1, -1)
        for i, layer in enumerate(self.hidden):
            x = layer(x)
            if self.norms is not None:
                x = self.norms[i](x)
            x = torch.relu(x)
        q = self.out(x).float()                                               # float32 under bf16 autocast too
        return q.view(2, q.shape[1], self.num_objectives, self.num_actions)
