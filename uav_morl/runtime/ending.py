"""How a node leaves, the same under every runtime: what it still handles, and how long it waits for its readers.

A finished or stopped node first handles what has arrived. A lossless node (the recorder, the Rerun node) goes on
until nothing has come for ``QUIET_SECONDS``, at most ``LOSSLESS_DRAIN_SECONDS``; another node for at most
``DRAIN_SECONDS`` or until nothing has come for ``BRIEF_QUIET_SECONDS``. Then its writers wait, at most
``ACK_SECONDS`` all together, until every reliable reader has acknowledged what they wrote: a reader that lags
(the recorder runs niced, and a loaded machine schedules it late) then holds everything before the writer's
participant is gone and can no longer resend. A reader that left
is unmatched and not waited for; one that died unannounced is waited for until the bound.
"""

DRAIN_SECONDS = 1.0
QUIET_SECONDS = 0.5
LOSSLESS_DRAIN_SECONDS = 10.0
BRIEF_QUIET_SECONDS = 0.1           # another node: what is still arriving in this long
ACK_SECONDS = 10.0


def drain_bound(lossless: bool) -> tuple[float, float]:
    """(at most this long, until nothing came for this long) for a node that is leaving."""
    return (LOSSLESS_DRAIN_SECONDS, QUIET_SECONDS) if lossless else (DRAIN_SECONDS, BRIEF_QUIET_SECONDS)
