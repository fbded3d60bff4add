"""Discovery by ROS 2 Jazzy's conventions: the domain, how far to look for peers, and the Cyclone DDS configuration
that follows from them (DESIGN.md §6).

The environment says it, as for every ROS 2 process:

* ``ROS_DOMAIN_ID`` — 0..232 (default 0);
* ``ROS_AUTOMATIC_DISCOVERY_RANGE`` — ``LOCALHOST``, ``SUBNET``, ``OFF`` or ``SYSTEM_DEFAULT``;
* ``ROS_STATIC_PEERS`` — addresses to reach beyond the range, ``;``-separated;
* ``CYCLONEDDS_URI`` — when the user set it, Cyclone's whole configuration: nothing here overrides it;
* ``FASTRTPS_DEFAULT_PROFILES_FILE`` (or ``FASTDDS_DEFAULT_PROFILES_FILE``) — likewise for Fast DDS, rclpy's.

:func:`cyclone_config` maps a range to Cyclone's configuration as rmw_cyclonedds_cpp does, with two departures,
both for the loopback graph: ``LOCALHOST`` binds the loopback interface itself (rmw_cyclonedds only sends to
localhost, while still advertising the default interface's address), and it re-announces the participant every
:data:`SPDP_INTERVAL` instead of Cyclone's 30 s. Without multicast, a participant that joins late is heard at
once by Cyclone peers (they answer its first announcement) but a Fast DDS participant that announces by multicast
(rclpy's default range, SUBNET) hears a unicast-only Cyclone participant only at that participant's next
periodic announcement.

Fast DDS (the rclpy runtime) gets its range from rcl itself; :func:`configure_fastdds` only shortens its participant
announcement from 3 s to 0.5 s (``fastdds_discovery.xml``). Measured on 2 loaded cores, a late rclpy node first
heard the pose of an rclpy graph after up to 2.0 s (12 joins) with Fast DDS's period, after at most 0.67 s with
this one; against a Cyclone graph, after at most 0.43 s.

Unset, the range is ``LOCALHOST`` here, not rcl's ``SUBNET``: the graph offers nothing beyond this machine unless
asked to. ``uav-morl launch`` passes that default on to rclpy nodes too, so both runtimes look as far. A value
outside the allowed ones is refused (rcl warns and falls back to LOCALHOST): a typo should not silently change
who sees the graph.
"""

import os
import sys
from pathlib import Path

from uav_morl import UserError

RANGES = ("LOCALHOST", "SUBNET", "OFF", "SYSTEM_DEFAULT")
DEFAULT_RANGE = "LOCALHOST"
MAX_DOMAIN_ID = 232                # the highest domain whose RTPS ports fit in 16 bits on Linux
SPDP_INTERVAL = "0.5s"
"""How often a unicast-only Cyclone participant re-announces itself: the longest a Fast DDS participant announcing
by multicast waits to find it (Cyclone's default is 30 s)."""
MAX_PARTICIPANT_INDEX = 32
"""Participants (of either runtime) one host holds on a domain; rmw_cyclonedds and rmw_fastrtps use 32 too, and
a unicast announcement goes to each of the 33 ports."""


class DiscoveryError(UserError, ValueError):
    """An environment variable of ROS 2's discovery with a value outside the allowed ones."""


def domain_id(env=os.environ) -> int:
    raw = env.get("ROS_DOMAIN_ID", "").strip() or "0"
    try:
        value = int(raw)
    except ValueError:
        value = -1
    if not 0 <= value <= MAX_DOMAIN_ID:
        raise DiscoveryError(f"ROS_DOMAIN_ID must be an integer in 0..{MAX_DOMAIN_ID}, got {raw!r}")
    return value


def discovery_range(env=os.environ) -> str:
    if env.get("ROS_LOCALHOST_ONLY", "") == "1":          # deprecated in Jazzy, still honoured by rcl
        return "LOCALHOST"
    raw = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip()
    if not raw:
        return DEFAULT_RANGE
    if raw not in RANGES:
        raise DiscoveryError(f"ROS_AUTOMATIC_DISCOVERY_RANGE must be one of {', '.join(RANGES)} (or unset), "
                             f"got {raw!r}")
    return raw


def static_peers(env=os.environ) -> list[str]:
    if env.get("ROS_LOCALHOST_ONLY", "") == "1":
        return []
    return [p.strip() for p in env.get("ROS_STATIC_PEERS", "").split(";") if p.strip()]


def cyclone_config(range_: str, peers: list[str]) -> str | None:
    """Cyclone's configuration for a discovery range and static peers; None: Cyclone's own defaults."""
    if range_ == "SYSTEM_DEFAULT":
        _ignored(peers, "SYSTEM_DEFAULT leaves discovery to Cyclone's own configuration")
        return None
    general, discovery = [], []
    if range_ == "OFF":
        _ignored(peers, "discovery is OFF")
        # a tag no other process carries: nothing is discovered, as with rmw_cyclonedds
        general.append("<AllowMulticast>false</AllowMulticast>")
        discovery += ["<ParticipantIndex>none</ParticipantIndex>", f"<Tag>ros_discovery_off_{os.getpid()}</Tag>"]
    else:
        if range_ == "LOCALHOST":
            if not peers:                  # with static peers Cyclone must use an interface that reaches them
                general.append("<Interfaces><NetworkInterface name=\"lo\"/></Interfaces>")
            general.append("<AllowMulticast>false</AllowMulticast>")
            peers = ["127.0.0.1"] + peers
            discovery.append(f"<SPDPInterval>{SPDP_INTERVAL}</SPDPInterval>")
        discovery += ["<ParticipantIndex>auto</ParticipantIndex>",
                      f"<MaxAutoParticipantIndex>{MAX_PARTICIPANT_INDEX}</MaxAutoParticipantIndex>"]
        if peers:
            discovery.append("<Peers>" + "".join(f"<Peer address=\"{p}\"/>" for p in peers) + "</Peers>")
    return ("<CycloneDDS><Domain id=\"any\"><General>" + "".join(general) + "</General><Discovery>"
            + "".join(discovery) + "</Discovery></Domain></CycloneDDS>")


def _ignored(peers: list[str], why: str) -> None:
    if peers:
        print(f"[WARN] ROS_STATIC_PEERS ({';'.join(peers)}) ignored: {why}", file=sys.stderr)


_generated: str | None = None


def configure_cyclone() -> None:
    """Put the configuration of the environment's discovery settings into ``CYCLONEDDS_URI`` (inherited by child
    processes), unless the user set ``CYCLONEDDS_URI``; raises :class:`DiscoveryError` on a bad setting."""
    global _generated
    domain_id()
    range_, peers = discovery_range(), static_peers()
    current = os.environ.get("CYCLONEDDS_URI")
    if current and current != _generated:
        return                                             # the user's configuration
    config = cyclone_config(range_, peers)
    if config is None:
        os.environ.pop("CYCLONEDDS_URI", None)
    else:
        os.environ["CYCLONEDDS_URI"] = config
    _generated = config


FASTDDS_PROFILE = Path(__file__).with_name("fastdds_discovery.xml")


def configure_fastdds() -> None:
    """Fast DDS's participants re-announce themselves every 0.5 s (:data:`FASTDDS_PROFILE`), unless the user has
    a profile of their own or leaves discovery to the middleware (``SYSTEM_DEFAULT``, ``OFF``)."""
    if os.environ.get("FASTRTPS_DEFAULT_PROFILES_FILE") or os.environ.get("FASTDDS_DEFAULT_PROFILES_FILE"):
        return
    if discovery_range() in ("LOCALHOST", "SUBNET"):
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(FASTDDS_PROFILE)


def graph_environment(env: dict[str, str]) -> dict[str, str]:
    """The environment of a graph's processes: the discovery range made explicit, so that rclpy nodes (whose rcl
    default is SUBNET) look as far as the Cyclone ones."""
    env = dict(env)
    if not env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") and env.get("ROS_LOCALHOST_ONLY", "") != "1":
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = DEFAULT_RANGE
    return env
