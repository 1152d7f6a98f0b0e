"""Two Linux network namespaces joined by a veth pair: two "hosts" on one machine (tests, benchmark).

Each namespace has its loopback and one end of the veth pair with an address
on a private /24, and a multicast route over the pair, so DDS discovery with
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (multicast 239.255.0.1, UDP ports
7400 + 250 * domain ...) sees the other side as it would a second machine.
Needs root (``ip netns``); :func:`unavailable_reason` says why it cannot be
made. :class:`TwoHosts` removes both namespaces (and with them the veth pair)
on exit, also after an exception; :func:`remove_stale` removes those of dead
processes (a run killed with SIGKILL).

A network namespace shares the machine's CPUs. ``TwoHosts(own_cores=True)`` also gives each side
CPUs of its own (:func:`core_split`: the first half of this process's CPUs to ``a``, the rest to ``b``),
as two machines have: without it the two sides of a lockstep ping-pong often meet on one core,
where each wake-up of the other side preempts the sender (measured in docs/benchmarks/graph.md).
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from typing import Optional, Sequence

PREFIX = "mrnav-ns"


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=30)


def unavailable_reason() -> Optional[str]:
    """None when namespaces can be made here; else why not (for a test's skip message)."""
    if shutil.which("ip") is None:
        return "the 'ip' command (iproute2) is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add); this process is not root"
    probe = f"{PREFIX}-probe-{os.getpid()}"
    made = _ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"'ip netns add' failed: {made.stderr.strip() or made.returncode}"
    _ip("netns", "del", probe, check=False)
    return None


def remove_stale() -> list[str]:
    """Delete the namespaces of mrnav processes that no longer run; returns their names."""
    listed = _ip("netns", "list", check=False).stdout.split("\n")
    removed = []
    for line in listed:
        name = line.split(" ")[0]
        m = re.fullmatch(rf"{PREFIX}-(\d+)-[ab]", name)
        if m and not os.path.exists(f"/proc/{m.group(1)}"):
            _ip("netns", "del", name, check=False)
            removed.append(name)
    return removed


def core_split(cpus: Optional[Sequence[int]] = None) -> Optional[dict]:
    """``{"a": [...], "b": [...]}``: the first half of ``cpus`` (default: the CPUs this process may run on) and
    the rest, each sorted; None with fewer than two CPUs."""
    cpus = sorted(os.sched_getaffinity(0) if cpus is None else cpus)
    if len(cpus) < 2:
        return None
    half = len(cpus) // 2
    return {"a": cpus[:half], "b": cpus[half:]}


_ON_CORES = "import os, sys; os.sched_setaffinity(0, {int(c) for c in sys.argv[1].split(',')}); " \
            "os.execvp(sys.argv[2], sys.argv[2:])"
"""Run ``argv[2:]`` on the CPUs listed in ``argv[1]`` (the affinity is inherited by every child)."""


class TwoHosts:
    """Namespaces ``a`` and ``b`` (addresses ``10.<n>.<m>.1`` and ``.2``) joined by a veth pair.

    Use as a context manager; :meth:`command` prefixes a command line to run it inside one of them (with
    ``own_cores``, on that side's CPUs of :func:`core_split`, when the machine has two or more).
    """

    def __init__(self, tag: Optional[int] = None, own_cores: bool = False) -> None:
        self.cores = core_split() if own_cores else None
        tag = os.getpid() if tag is None else tag
        self.names = {"a": f"{PREFIX}-{tag}-a", "b": f"{PREFIX}-{tag}-b"}
        self.links = {"a": f"mrv{tag % 100000}a", "b": f"mrv{tag % 100000}b"}  # interface names: 15 chars max
        net = f"10.{200 + (tag >> 8) % 50}.{tag % 256}"
        self.addresses = {"a": f"{net}.1", "b": f"{net}.2"}

    def __enter__(self) -> "TwoHosts":
        try:
            self.create()
        except BaseException:
            self.remove()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.remove()

    def create(self) -> None:
        remove_stale()
        for side in "ab":
            _ip("netns", "add", self.names[side])
        _ip("link", "add", self.links["a"], "type", "veth", "peer", "name", self.links["b"])
        for side in "ab":
            ns, link = self.names[side], self.links[side]
            _ip("link", "set", link, "netns", ns)
            _ip("-n", ns, "addr", "add", f"{self.addresses[side]}/24", "dev", link)
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "link", "set", link, "multicast", "on", "up")
            _ip("-n", ns, "route", "add", "224.0.0.0/4", "dev", link)

    def remove(self) -> None:
        """Delete both namespaces (idempotent); the veth pair goes with them."""
        for side in "ab":
            _ip("netns", "del", self.names[side], check=False)
        _ip("link", "del", self.links["a"], check=False)  # only if it never moved into a namespace

    def exists(self) -> bool:
        listed = _ip("netns", "list", check=False).stdout
        return any(name in listed for name in self.names.values())

    def command(self, side: str, cmd: Sequence[str]) -> list[str]:
        """``cmd`` run inside namespace ``side`` (``a`` or ``b``), on its own CPUs if it has some."""
        pin = [sys.executable, "-c", _ON_CORES, ",".join(map(str, self.cores[side]))] if self.cores else []
        return ["ip", "netns", "exec", self.names[side], *pin, *cmd]
