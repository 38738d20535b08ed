"""A ROS_DOMAIN_ID that no other DDS participant on this host uses.

DDS (RTPS) derives every port of a participant from its domain id d: the
discovery multicast port ``PB + DG d`` and the unicast ports
``PB + DG d + d1 + PG i`` / ``+ d3 + PG i`` for participant i, with the
specification's defaults PB = 7400, DG = 250, PG = 2, d1 = 10, d3 = 11
(Fast DDS, Cyclone DDS and Connext use them). So the UDP ports
``[7400 + 250 d, 7400 + 250 (d + 1))`` belong to domain d, and a domain with
no port of that range bound on this host (``/proc/net/udp``, ``udp6``) has
no participant here; with discovery kept on localhost
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) none elsewhere can join it.
"""

from __future__ import annotations

import random
from pathlib import Path

PORT_BASE = 7400
DOMAIN_GAIN = 250
#: the ids whose ports stay clear of Linux' ephemeral range (ROS 2 docs: 0..101)
DOMAIN_IDS = range(1, 102)


def domain_ports(domain_id: int) -> range:
    """The UDP ports RTPS uses for ``domain_id``."""
    lo = PORT_BASE + DOMAIN_GAIN * int(domain_id)
    return range(lo, lo + DOMAIN_GAIN)


def bound_udp_ports() -> set[int]:
    """Local UDP ports bound on this host (IPv4 and IPv6), from /proc/net."""
    ports: set[int] = set()
    for name in ("udp", "udp6"):
        try:
            lines = Path("/proc/net", name).read_text().splitlines()[1:]
        except OSError:
            continue
        for ln in lines:
            fields = ln.split()
            if len(fields) > 1 and ":" in fields[1]:
                ports.add(int(fields[1].rsplit(":", 1)[1], 16))
    return ports


def busy_domains(ids=DOMAIN_IDS) -> set[int]:
    """The domain ids among ``ids`` with a participant on this host."""
    ports = bound_udp_ports()
    return {d for d in ids if any(p in ports for p in domain_ports(d))}


def free_domain(ids=DOMAIN_IDS, rng: random.Random | None = None) -> int:
    """A random domain id among ``ids`` with no participant on this host.
    Raises RuntimeError when every one is taken."""
    ids = list(ids)
    busy = busy_domains(ids)
    free = [d for d in ids if d not in busy]
    if not free:
        raise RuntimeError(
            f"every ROS domain id {ids[0]}..{ids[-1]} has participants on this host; give one with --domain-id"
        )
    return (rng or random.Random()).choice(free)
