"""Two Linux network namespaces joined by a veth pair: two "hosts" on one machine (tests, benchmark).

Each namespace has its loopback and one end of the veth pair with an address
on a private /24, and a multicast route over the pair, so DDS discovery with
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (multicast 239.255.0.1, UDP ports
7400 + 250 * domain ...) sees the other side as it would a second machine.
Needs root (``ip netns``); :func:`unavailable_reason` says why it cannot be
made. :class:`TwoHosts` removes both namespaces (and with them the veth pair)
on exit, also after an exception; :func:`remove_stale` removes those of dead
processes (a run killed with SIGKILL).
"""
from __future__ import annotations

import os
import re
import shutil
import subprocess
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


class TwoHosts:
    """Namespaces ``a`` and ``b`` (addresses ``10.<n>.<m>.1`` and ``.2``) joined by a veth pair.

    Use as a context manager; :meth:`command` prefixes a command line to run it inside one of them.
    """

    def __init__(self, tag: Optional[int] = None) -> None:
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
        """``cmd`` run inside namespace ``side`` (``a`` or ``b``)."""
        return ["ip", "netns", "exec", self.names[side], *cmd]
