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

**Hostile input.** No sample may stop a node. The runtimes decode each sample inside their per-sample guard; one
that does not decode (a string that is not UTF-8, truncated CDR, another type's bytes) is handed to
:meth:`Node.refused_sample` instead of a handler. Nodes refuse what they cannot use through :meth:`Node.refuse`,
which counts in the node's counters (``undecodable``, ``implausible_slots``, ``malformed``, …), logs the first
refusal of each kind on a topic and then at most one line per ``REFUSAL_LOG_SECONDS`` with the count since, and
the counts go out on ``/mission/status``: the runtimes call :meth:`Node.refusals_due` after handling
what arrived, which publishes the node's status at most once per ``REFUSAL_STATUS_SECONDS`` while refusals are
new. Values are quoted to a short prefix (:func:`msg_adapters.quoting.quote`).

Before a handler runs, the runtime sets ``arrived_ns``: when the message arrived, in ``time.time_ns()`` terms
(the writer's source timestamp where the middleware gives one, so queueing in the reader is included).
"""

import time
from typing import Any, Callable, Protocol

from msg_adapters.builtin_interfaces import Time
from msg_adapters.conversions import MalformedMessage
from msg_adapters.diagnostic_msgs import DiagnosticArray, DiagnosticStatus, KeyValue
from msg_adapters.quoting import quote
from msg_adapters.std_msgs import Header
from msg_adapters.topics import STATUS


REFUSAL_LOG_SECONDS = 10.0
"""After the first refusal of a kind on a topic, at most one log line per this many seconds (with the count)."""
REFUSAL_STATUS_SECONDS = 1.0
"""While refusals are new, the node's status goes out at most once per this many seconds."""
STATUS_TEXT = 400
"""Characters of a status message or value at most."""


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
    arrived_ns: int | None = None
    """When the message being handled arrived (``time.time_ns()`` terms), set by the runtime before each handler."""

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

    # --- refused input ------------------------------------------------------------------------------------
    def refuse(self, topic: str, counter: str, why: str, kind: str = "", what: str = "a message") -> None:
        """Count a refused input in the node's ``counters[counter]`` (a node without ``counters``: the base's own)
        and log it: the first of each ``kind`` (default: the counter) on a topic at once, then at most one line
        per ``REFUSAL_LOG_SECONDS`` with the count since. ``why`` must quote values short already."""
        state = self._refusal_state()
        counters = getattr(self, "counters", None)
        counters = counters if isinstance(counters, dict) else state["counts"]
        counters[counter] = counters.get(counter, 0) + 1
        state["last"] = f"{counter} on {topic}: {why}"[:STATUS_TEXT]
        state["new"] = True
        now = time.monotonic()
        key = (topic, counter, kind)
        seen, since = state["logged"].get(key, (None, 0))
        if seen is None or now - seen >= REFUSAL_LOG_SECONDS:
            more = f" ({since:,} more like it since the last report)" if since else ""
            self.bus.log("warn", f"refused {what} on {topic} ({counter}): {why}{more}"[:2 * STATUS_TEXT]
                         + f" [counted on /mission/status; logged at most every {REFUSAL_LOG_SECONDS:g} s]")
            state["logged"][key] = (now, 0)
        else:
            state["logged"][key] = (seen, since + 1)

    def refused_sample(self, topic: str, error: Exception) -> None:
        """A sample of ``topic`` that did not decode (called by the runtimes)."""
        self.refuse(topic, "undecodable", f"{type(error).__name__}: {quote(str(error))}", kind=type(error).__name__,
                    what="a sample that does not decode")

    def refusals_due(self, now: float) -> bool:
        """Publish the status if refusals are new and the last such status is ``REFUSAL_STATUS_SECONDS`` old;
        True when it did (called by the runtimes after handling what arrived; ``now`` in their clock)."""
        state = self._refusal_state()
        if not state["new"] or now < state["next_status"] or not hasattr(self, "bus"):
            return False
        state["new"], state["next_status"] = False, now + REFUSAL_STATUS_SECONDS
        self.publish_status(f"refused input: {state['last']}", DiagnosticStatus.WARN)
        return True

    def refusal_values(self) -> dict[str, Any]:
        state = self._refusal_state()
        return {**state["counts"], **({"last_input_refused": state["last"]} if state["last"] else {})}

    def _refusal_state(self) -> dict:
        if "_refusals" not in self.__dict__:                 # per instance (subclasses define their own __init__)
            self._refusals = {"counts": {}, "last": "", "new": False, "next_status": float("-inf"), "logged": {}}
        return self._refusals

    # --- diagnostics --------------------------------------------------------------------------------------
    def status_values(self) -> dict[str, Any]:
        return {}

    def publish_status(self, message: str = "running", level: int = DiagnosticStatus.OK) -> None:
        merged = {**self.status_values(), **self.refusal_values()}
        # a safety net under the quoting: no status text grows with what a sender sent
        values = [KeyValue(str(k)[:STATUS_TEXT], _text(v)[:STATUS_TEXT]) for k, v in merged.items()]
        status = DiagnosticStatus(level, f"uav_morl/{self.name}", message[:STATUS_TEXT], "uav_morl", values)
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
