"""Pick a ROS_DOMAIN_ID that no other mrnav run on this machine is using.

DDS discovers every participant on the same domain, so two test runs, or a
test and a demo, on one machine would see each other's topics. Each run takes
an exclusive ``flock`` on ``<tmp>/mrnav-ros-domain-<N>.lock`` for a domain N in
1..101 (the safe range on Linux) and keeps it while it lives; the lock is
released by the kernel when the process exits, even on ``kill -9``. The environment variable
``MRNAV_DOMAIN_IDS`` (``LO-HI`` or one id, within 0..232) narrows the range picked from, for a machine
or network whose other ROS users hold some domains. The
launchers of a graph split over hosts (``--only``) may also run on one host:
they share the domain, so each takes a *shared* lock on it, which another split
launcher can share and no whole run (nor :func:`pick_domain_id`) can take.
"""
from __future__ import annotations

import fcntl
import json
import os
import random
import tempfile
from typing import IO, Optional

_held: dict[int, IO] = {}

DOMAIN_MIN = 1
DOMAIN_MAX = 101


def _lock_path(domain_id: int) -> str:
    return os.path.join(tempfile.gettempdir(), f"mrnav-ros-domain-{domain_id}.lock")


def claim_domain_id(domain_id: int, shared: bool = False) -> bool:
    """Try to hold domain ``domain_id`` for this process; True if it is now ours.

    ``shared``: hold it together with other shared holders (the launchers of one split graph), never with an
    exclusive one (a whole run); an exclusive claim fails while anyone holds the domain.
    """
    if domain_id in _held:
        return True
    handle = open(_lock_path(domain_id), "a+")
    try:
        fcntl.flock(handle, (fcntl.LOCK_SH if shared else fcntl.LOCK_EX) | fcntl.LOCK_NB)
    except OSError:
        handle.close()
        return False
    _held[domain_id] = handle
    record_holder(domain_id)
    return True


def held_here() -> set:
    """The domain ids this process holds (claimed and not released)."""
    return set(_held)


def record_holder(domain_id: int, **info: str) -> None:
    """Write this process's pid and ``info`` (e.g. ``out=...``) into the lock file of a domain it holds."""
    handle = _held.get(domain_id)
    if handle is None:
        return
    handle.seek(0)
    handle.truncate()
    handle.write(json.dumps({"pid": os.getpid(), **info}) + "\n")
    handle.flush()


def domain_holder(domain_id: int) -> Optional[dict]:
    """What the holder of a domain wrote with :func:`record_holder` (``pid``, ``out``...), or None."""
    try:
        with open(_lock_path(domain_id)) as fh:
            doc = json.loads(fh.read() or "null")
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


RANGE_VARIABLE = "MRNAV_DOMAIN_IDS"
HIGHEST = 232  # the largest ROS domain id (ROS 2 documents 0..232; on Linux 102..232 may meet the ephemeral ports)


def domain_range(env: Optional[dict] = None) -> tuple[int, int]:
    """(lowest, highest) domain id that :func:`pick_domain_id` picks from: ``MRNAV_DOMAIN_IDS`` of ``env``
    (default ``os.environ``), ``LO-HI`` or a single id, else [1, 101].

    Raises
    ------
    ValueError
        When the variable is set to anything else, or outside 0..232, or with LO above HI.
    """
    text = (os.environ if env is None else env).get(RANGE_VARIABLE, "").strip()
    if not text:
        return DOMAIN_MIN, DOMAIN_MAX
    parts = text.split("-")
    try:
        lo, hi = (int(parts[0]), int(parts[-1])) if len(parts) <= 2 else (None, None)
    except ValueError:
        lo = hi = None
    if lo is None or hi is None or not 0 <= lo <= hi <= HIGHEST:
        raise ValueError(f"{RANGE_VARIABLE}={text!r}: give LO-HI or one domain id, 0 <= LO <= HI <= {HIGHEST} "
                         f"(e.g. 201-216)")
    return lo, hi


def pick_domain_id(seed: Optional[int] = None) -> int:
    """Claim and return a free ROS domain id in [1, 101], or in the range of ``MRNAV_DOMAIN_IDS``
    (:func:`domain_range`): one that no mrnav process holds, this one included.

    Raises
    ------
    RuntimeError
        When every domain id in the range is held by another mrnav process.
    ValueError
        When ``MRNAV_DOMAIN_IDS`` is malformed.
    """
    lo, hi = domain_range()
    ids = list(range(lo, hi + 1))
    random.Random(seed if seed is not None else os.getpid()).shuffle(ids)
    for domain_id in ids:
        # never one this process holds already (a claim of it would succeed): a second graph of the same process
        # on it would see the first one's topics (a launch's start gate took a held graph's robots for its own)
        if domain_id not in _held and claim_domain_id(domain_id):
            return domain_id
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {lo}..{hi}"
                       f"{f' ({RANGE_VARIABLE})' if (lo, hi) != (DOMAIN_MIN, DOMAIN_MAX) else ''}: "
                       f"all are held by other mrnav runs")


def release_domain_id(domain_id: int) -> None:
    """Give a claimed domain id back (also happens automatically when the process exits).

    Its holder record is cleared first, so that no launcher takes the domain for handed down by this process.
    """
    handle = _held.pop(domain_id, None)
    if handle is not None:
        handle.seek(0)
        handle.truncate()
        handle.flush()
        fcntl.flock(handle, fcntl.LOCK_UN)
        handle.close()


DISCOVERY_RANGES = {"localhost": "LOCALHOST", "subnet": "SUBNET"}


def discovery_environment(discovery: Optional[str] = None, base: Optional[dict] = None) -> dict:
    """``{"ROS_AUTOMATIC_DISCOVERY_RANGE": ...}`` for ``discovery`` (``localhost`` or ``subnet``).

    None keeps the range already in ``base`` (default ``os.environ``), else
    ``LOCALHOST``. ``ROS_STATIC_PEERS`` (semicolon-separated hosts reached by
    unicast whatever the range) is left as the environment has it.
    """
    env = os.environ if base is None else base
    if discovery is None:
        return {"ROS_AUTOMATIC_DISCOVERY_RANGE": env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "LOCALHOST"}
    return {"ROS_AUTOMATIC_DISCOVERY_RANGE": DISCOVERY_RANGES[discovery]}


def ros_environment(domain_id: int, base: Optional[dict] = None) -> dict:
    """Environment for a child ROS process on ``domain_id`` with discovery kept on this host (unless the
    environment's ``ROS_AUTOMATIC_DISCOVERY_RANGE`` says otherwise, see :func:`discovery_environment`)."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.update(discovery_environment(None, env))
    env["PYTHONUNBUFFERED"] = "1"
    env.setdefault("RCUTILS_COLORIZED_OUTPUT", "0")
    return env
