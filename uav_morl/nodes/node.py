"""What a node of the graph is, apart from any middleware: a plain class with the logic.

A node declares the topics it publishes and the handlers of those it subscribes to; a runtime
(:mod:`uav_morl.runtime`) binds it to rclpy, to Cyclone DDS or to an in-process bus and then

* calls ``start(bus)`` once,
* calls a subscription's handler with each message (an IdlStruct of :mod:`msg_adapters`),
* calls ``tick(now)`` whenever it is idle; ``tick`` returns the seconds until it next wants to be called,
* stops when ``finished`` is True (the simulator after its missions) or on a signal, calls ``close()`` and logs the
  lines of ``report()``;
* hands a parameter set while the node runs (ROS 2's parameter service, where the runtime has one) to
  ``set_parameter``.

A handler that raises :class:`msg_adapters.conversions.MalformedMessage` has refused the message: the runtime
does nothing more, the node has counted and logged it.
"""

import time
from typing import Any, Callable, Protocol

from msg_adapters.builtin_interfaces import Time
from msg_adapters.conversions import MalformedMessage
from msg_adapters.diagnostic_msgs import DiagnosticArray, DiagnosticStatus, KeyValue
from msg_adapters.std_msgs import Header
from msg_adapters.topics import STATUS


class Bus(Protocol):
    def publish(self, topic: str, msg: Any) -> None: ...
    def log(self, level: str, text: str) -> None: ...


class Node:
    name = "node"
    publishes: tuple[str, ...] = ()
    subscribes: tuple[str, ...] = ()
    finished = False
    lossless = False
    """Subscriptions keep every sample until taken (DDS keep-all, the writer waits) instead of the last 10."""
    raw = False
    """Handlers receive the CDR bytes of each message (with its encapsulation header) instead of the message, and,
    where the runtime knows it, the writer's timestamp in ns since the epoch as a second argument."""
    batch_seconds = 0.0
    """After handling what arrived, the runtime waits this long before looking again, so that samples are taken
    many at a time (a recorder: one wake-up per batch instead of one per message; with ``lossless`` nothing is
    dropped meanwhile). 0: handle each sample as it arrives."""

    def subscriptions(self) -> dict[str, Callable[[Any], None]]:
        return {}

    def start(self, bus: Bus) -> None:
        self.bus = bus

    def tick(self, now: float) -> float:
        return 0.1

    def close(self) -> None:
        """Called once by the runtime when the node stops (finished, signalled): release files."""

    def report(self) -> list[str]:
        """Lines the runtime logs once the node has stopped (the simulator: each mission's summary, its counters)."""
        return []

    def set_parameter(self, name: str, value: Any) -> None:
        """Take a new value of a parameter declared ``read_only=False`` (:mod:`uav_morl.nodes.params`) while the node
        runs; raise :class:`~msg_adapters.conversions.MalformedMessage` to refuse it (the node counts and logs
        what it refuses, as for a malformed message)."""
        raise MalformedMessage(f"parameter {name!r} of {self.name} cannot change while it runs")

    # --- diagnostics --------------------------------------------------------------------------------------
    def status_values(self) -> dict[str, Any]:
        return {}

    def publish_status(self, message: str = "running", level: int = DiagnosticStatus.OK) -> None:
        values = [KeyValue(str(k), _text(v)) for k, v in self.status_values().items()]
        status = DiagnosticStatus(level, f"uav_morl/{self.name}", message, "uav_morl", values)
        self.bus.publish(STATUS, DiagnosticArray(Header(Time.from_seconds(time.time()), ""), [status]))


def _text(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_text(v) for v in value) + "]"
    return str(value)


def status_dict(msg: DiagnosticArray) -> dict[str, dict[str, str]]:
    """``{status name: {"message": ..., "level": ..., key: value, ...}}`` of a DiagnosticArray."""
    out = {}
    for s in msg.status:
        out[s.name] = {"message": s.message, "level": str(s.level), **{kv.key: kv.value for kv in s.values}}
    return out
