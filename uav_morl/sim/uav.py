"""UAV actions, dynamics and the safety controller (paper eq. 1–3 and Sec. III-B, DESIGN.md §2).

The UAV lives on the c-lattice; positions are lattice indices ``(i, j)`` for the point ``(i·c, j·c, h)``.
An action is *valid* when it keeps the UAV inside the area and keeps the mission feasible: the battery margin
``b − b_SC ≥ 0`` after the step, where ``b_SC`` is the battery of the shortest route to p_F. With margin 0 only
moves towards p_F remain, so a UAV that only takes valid actions always arrives: this is the paper's safety
controller expressed as an action mask.
"""

import numba
import numpy as np

HOVER, NORTH, WEST, SOUTH, EAST = range(5)
ACTIONS = ("hover", "north", "west", "south", "east")
NUM_ACTIONS = len(ACTIONS)
#: Lattice displacement of each action (eq. 1): north is +y, west is −x.
DX = np.array([0, 0, -1, 0, 1], dtype=np.int64)
DY = np.array([0, 1, 0, -1, 0], dtype=np.int64)


@numba.njit(cache=True)
def action_cost(action: int, move_cost: float, hover_cost: float) -> float:
    """Battery spent by an action (eq. 3)."""
    return hover_cost if action == HOVER else move_cost


@numba.njit(cache=True)
def battery_to_destination(i: int, j: int, fi: int, fj: int, move_cost: float) -> float:
    """b_SC: battery of the shortest lattice route to the destination, L1(p, p_F)/c moves."""
    return move_cost * (abs(i - fi) + abs(j - fj))


@numba.njit(cache=True)
def action_mask_into(out: np.ndarray, i: int, j: int, battery: float, fi: int, fj: int, ni: int, nj: int,
                     move_cost: float, hover_cost: float) -> None:
    """Write the validity (1) of each action into ``out`` (uint8, length 5)."""
    for a in range(NUM_ACTIONS):
        ti, tj = i + DX[a], j + DY[a]
        inside = 0 <= ti < ni and 0 <= tj < nj
        margin = battery - action_cost(a, move_cost, hover_cost) - battery_to_destination(ti, tj, fi, fj,
                                                                                          move_cost)
        out[a] = 1 if (inside and margin >= 0.0) else 0


@numba.njit(cache=True)
def toward_destination(i: int, j: int, fi: int, fj: int) -> int:
    """A move that shortens the route to the destination (x first), the safety controller's choice."""
    if fi > i:
        return EAST
    if fi < i:
        return WEST
    if fj > j:
        return NORTH
    if fj < j:
        return SOUTH
    return HOVER
