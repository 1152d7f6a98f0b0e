"""Which process a DDS endpoint belongs to, from its GID (pure): tells this run's nodes from another graph's.

With Fast DDS (the rmw of the PyPI wheels), an endpoint's GID starts with the participant's GUID
prefix: vendor id ``01 0f``, two bytes of host id, then the low 16 bits of the process id (little
endian). A run that knows the pids it started can thus tell whether a publisher on its topics is
one of its own nodes. Other DDS vendors lay the prefix out differently: there the answer is
"unknown" (None) and no endpoint is called foreign.
"""
from __future__ import annotations

from typing import Iterable, Optional

FASTDDS_VENDOR = b"\x01\x0f"


def endpoint_pid16(gid: Iterable[int]) -> Optional[int]:
    """Low 16 bits of the pid of the process owning an endpoint with this GID, or None when unknown."""
    raw = bytes(gid)
    if len(raw) < 6 or raw[:2] != FASTDDS_VENDOR:
        return None
    return int.from_bytes(raw[4:6], "little")


def is_foreign(gid: Iterable[int], pids: Iterable[int]) -> bool:
    """True when the endpoint surely belongs to none of ``pids`` (False when it does, or when unknown)."""
    owner = endpoint_pid16(gid)
    return owner is not None and owner not in {p & 0xFFFF for p in pids}
