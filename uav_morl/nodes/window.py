"""The slots a mission can have: what a node checks a message's slot against before adopting it.

The simulator's slot counter runs on across missions (:mod:`msg_adapters.conversions`): a mission that starts at
slot ``t0`` flies at most ``max_steps`` slots, ``t0 .. t0 + max_steps − 1``, leaves the slot after its last one
empty, and the next mission starts at most at ``t0 + max_steps + 1``. A node adopts a slot — stores it, grants it,
decides it, moves its expectations to it — only inside ``[t0, t0 + max_steps + 1]``, the current mission's slots
and the first slot of the next one (whose first messages may come before its device positions do). A slot outside
is refused and counted (``implausible_slots``): a single message stamped 10⁹ would otherwise become the slot that
every later, genuine one is "older" than, and stop the node for good.

The window opens at the first ``/devices/positions`` a node hears — there is nothing to check that one against —
and moves with each later one that starts within ``max_steps + 1`` slots of the current start.
"""

from msg_adapters.topics import DEVICE_POSITIONS

NEW, REPEAT, STALE, IMPLAUSIBLE = "new", "repeat", "stale", "implausible"


class MissionWindow:
    def __init__(self, max_steps: int):
        self.max_steps = int(max_steps)
        self.start: int | None = None

    @property
    def last(self) -> int:
        """The last slot a message of the current mission (or the next one's first) may carry."""
        return self.start + self.max_steps + 1

    def holds(self, slot: int) -> bool:
        """True for a slot of the current mission's window (any slot before the first mission is known)."""
        return self.start is None or self.start <= slot <= self.last

    def classify(self, t0: int) -> str:
        """What a mission start ``t0`` (the stamp of ``/devices/positions``) is to this window."""
        if self.start is None:
            return NEW
        if t0 == self.start:
            return REPEAT                      # a latched copy of the mission in progress
        if t0 < self.start:
            return STALE
        return NEW if t0 <= self.last else IMPLAUSIBLE

    def new_mission(self, t0: int, refuse) -> int | None:
        """``t0`` when a ``/devices/positions`` stamped ``t0`` starts a new mission, None for a copy of the mission in
        progress or an older one; an implausible start goes to ``refuse(topic, counter, why)`` (the node's
        :meth:`~uav_morl.nodes.node.Node.refuse`) and gives None."""
        kind = self.classify(t0)
        if kind == IMPLAUSIBLE:
            refuse(DEVICE_POSITIONS, "implausible_slots", f"a mission start at {self.describe(t0)}")
        return t0 if kind == NEW else None

    def open(self, t0: int) -> None:
        self.start = int(t0)

    def describe(self, slot: int) -> str:
        return (f"slot {slot:,} lies outside the mission's slots {self.start:,}..{self.last:,} (a mission has at most "
                f"max_steps = {self.max_steps} slots)")
