"""What crosses between the two hosts of a split graph, per step: RTPS datagrams and submessages per topic.

Runs the paper mission (or ``--scenario``) split over the two network namespaces of
:mod:`mrnav_sim.launch.netns` (planner and simulator in ``a``, the controllers in ``b``; ``--discovery subnet``,
the step bridge and batched step records as a split graph has them by default; removed in every case) and
captures every IPv4/UDP frame on namespace ``a``'s end of the veth pair with a raw ``AF_PACKET`` socket (no
tcpdump needed). Each RTPS message is split into its submessages; a DATA, HEARTBEAT or GAP is counted for the
writer that sent it and an ACKNACK for the writer it acknowledges, named by the topic the writer announced in
discovery (SEDP, captured from the start). Counted over the mission (the first to the last odometry batch on
the wire) and given per step: datagrams per direction and destination port (``7411 + 250 domain + 2 slot``:
one participant, i.e. one process), the submessage kinds sharing a datagram, and per topic. ``0x80`` is Fast
DDS's own submessage in front of most messages (not a datagram of its own).

Usage (root): ``.venv/bin/python bench/split_datagrams.py [--scenario FILE] [--bag] [--env K=V ...]``
(``--env``: environment of both launchers, e.g. ``MRNAV_STEP_BRIDGE=0`` to count without the bridge).
``--role sniff IFACE OUT`` is the script's own capture process (run inside namespace ``a``).
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SUBMESSAGES = {0x01: "PAD", 0x06: "ACKNACK", 0x07: "HEARTBEAT", 0x08: "GAP", 0x09: "INFO_TS", 0x0c: "INFO_SRC",
               0x0e: "INFO_DST", 0x12: "NACK_FRAG", 0x13: "HEARTBEAT_FRAG", 0x15: "DATA", 0x16: "DATA_FRAG"}
BUILTIN = {"000100c2": "(participant discovery)", "000003c2": "(SEDP publications)",
           "000004c2": "(SEDP subscriptions)", "000200c2": "(liveliness)"}
SEDP_WRITERS = (0x000003c2, 0x000004c2)
PID_SENTINEL, PID_TOPIC_NAME, PID_ENDPOINT_GUID = 0x0001, 0x0005, 0x005a


def _parameters(data: bytes, little: bool) -> tuple[dict[int, bytes], int]:
    """An RTPS parameter list (id, length, value...) up to the sentinel: ({id: first value}, bytes it took)."""
    out, i, fmt = {}, 0, "<HH" if little else ">HH"
    while i + 4 <= len(data):
        pid, length = struct.unpack_from(fmt, data, i)
        i += 4
        if pid == PID_SENTINEL:
            break
        out.setdefault(pid, data[i:i + length])
        i += length
    return out, i


def _announced_topic(payload: bytes) -> tuple[str, str] | None:
    """(endpoint GUID hex, topic name) of an SEDP DATA's serialised payload, else None."""
    if len(payload) < 4:
        return None
    little = payload[1] in (1, 3)  # PL_CDR_LE / CDR_LE encapsulation
    params, _ = _parameters(payload[4:], little)
    if PID_ENDPOINT_GUID not in params or PID_TOPIC_NAME not in params:
        return None
    name = params[PID_TOPIC_NAME]
    n = struct.unpack_from("<I" if little else ">I", name)[0]
    return params[PID_ENDPOINT_GUID][:16].hex(), name[4:4 + n - 1].decode(errors="replace")


def rtps_submessages(rtps: bytes, topics: dict[str, str]) -> list[tuple[str, str]]:
    """The submessages of one RTPS message as (kind, writer GUID hex or ""); SEDP announcements go into ``topics``.

    INFO_TS and INFO_DST are left out (they only qualify the submessages after them).
    """
    src, dst, out, i = rtps[8:20].hex(), "", [], 20
    while i + 4 <= len(rtps):
        sid, flags = rtps[i], rtps[i + 1]
        little = bool(flags & 1)
        length = struct.unpack_from("<H" if little else ">H", rtps, i + 2)[0]
        body = rtps[i + 4:i + 4 + length] if length else rtps[i + 4:]
        writer = ""
        if sid == 0x0c:
            src = body[8:20].hex()
        elif sid == 0x0e:
            dst = body[0:12].hex()
        elif sid in (0x15, 0x16):
            writer = src + body[8:12].hex()
            if sid == 0x15 and struct.unpack(">I", body[8:12])[0] in SEDP_WRITERS:
                payload = body[4 + struct.unpack_from("<H" if little else ">H", body, 2)[0]:]
                if flags & 2:  # inline QoS first
                    payload = payload[_parameters(payload, little)[1]:]
                announced = _announced_topic(payload)
                if announced:
                    topics[announced[0]] = announced[1]
        elif sid in (0x07, 0x08):
            writer = src + body[4:8].hex()
        elif sid == 0x06:
            writer = dst + body[4:8].hex()  # the acknowledged writer is on the receiving side
        if sid not in (0x09, 0x0e):
            out.append((SUBMESSAGES.get(sid, f"0x{sid:02x}"), writer))
        if length == 0:
            break
        i += 4 + length
    return out


def sniff(iface: str, out: Path) -> None:
    """Capture until SIGTERM; write every RTPS datagram (time, source, destination port, submessages) as JSON."""
    sock = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.ntohs(0x0003))
    sock.bind((iface, 0))
    sock.settimeout(0.2)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    topics: dict[str, str] = {}
    datagrams = []
    print("ready", flush=True)
    while not stop:
        try:
            frame = sock.recv(65535)
        except socket.timeout:
            continue
        if len(frame) < 42 or frame[12:14] != b"\x08\x00" or frame[23] != 17:  # IPv4, UDP
            continue
        udp = 14 + (frame[14] & 15) * 4
        rtps = frame[udp + 8:]
        if rtps[:4] != b"RTPS":
            continue
        datagrams.append((time.monotonic(), socket.inet_ntoa(frame[26:30]), struct.unpack_from(">H", frame, udp + 2)[0],
                          rtps_submessages(rtps, topics)))
    out.write_text(json.dumps({"topics": topics, "datagrams": datagrams}))


def _name(writer: str, topics: dict[str, str]) -> str:
    if not writer:
        return ""
    return topics.get(writer, BUILTIN.get(writer[24:], writer))


def report(capture: dict, addresses: dict[str, str]) -> list[str]:
    """Lines: the mission window's datagrams and submessages per step (see the module docstring)."""
    topics, datagrams = capture["topics"], capture["datagrams"]
    odom = {w for w, t in topics.items() if t == "rt/mrnav/bridge/odom"}
    batch_times = [t for t, _, _, subs in datagrams for kind, w in subs if kind == "DATA" and w in odom]
    if not batch_times:
        return ["no odometry batch crossed the veth (no step bridge, or the run failed): counting the whole run"] + \
            report_window(datagrams, topics, addresses, 0, float("inf"), 1)
    t0, t1 = min(batch_times), max(batch_times)
    return report_window(datagrams, topics, addresses, t0, t1, len(batch_times))


def report_window(datagrams, topics, addresses, t0: float, t1: float, steps: int) -> list[str]:
    side = {addresses["a"]: "a -> b", addresses["b"]: "b -> a"}
    per_dest, kinds, per_topic = Counter(), Counter(), Counter()
    for t, src, port, subs in datagrams:
        if not t0 <= t <= t1:
            continue
        per_dest[(side.get(src, src), port)] += 1
        kinds[" + ".join(sorted({k for k, _ in subs}))] += 1
        for kind, writer in subs:
            if kind != "0x80":
                per_topic[(kind, _name(writer, topics), side.get(src, src))] += 1
    lines = [f"{steps} steps (odometry batches on the veth) in {t1 - t0:.3f} s; per step:",
             "", "| direction | destination port (one process) | datagrams per step |", "|---|---|---|"]
    lines += [f"| {d} | {p} | {n / steps:.2f} |" for (d, p), n in sorted(per_dest.items())]
    for d in ("a -> b", "b -> a"):
        lines.append(f"| {d} | all | {sum(n for (dd, _), n in per_dest.items() if dd == d) / steps:.2f} |")
    lines += ["", "| submessages in one datagram | per step |", "|---|---|"]
    lines += [f"| {k} | {n / steps:.2f} |" for k, n in kinds.most_common()]
    lines += ["", "| submessage | writer's topic | direction | per step | in the window |", "|---|---|---|---|---|"]
    lines += [f"| {k} | {t} | {d} | {n / steps:.2f} | {n} |" for (k, t, d), n in per_topic.most_common() if n >= 3]
    return lines


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default=str(REPO / "config" / "paper_three_robots.yaml"),
                        help="scenario file (default: the paper mission)")
    parser.add_argument("--bag", action="store_true", help="record the bag on both sides (default: none)")
    parser.add_argument("--env", nargs="*", default=[], metavar="K=V", help="environment of both launchers")
    parser.add_argument("--timeout", type=float, default=60.0, help="the launchers' --timeout [s]")
    parser.add_argument("--role", nargs=3, metavar=("sniff", "IFACE", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.role:
        sniff(args.role[1], Path(args.role[2]))
        return 0
    from mrnav_sim.launch.netns import TwoHosts, unavailable_reason
    from mrnav_sim.ros.domain import pick_domain_id

    reason = unavailable_reason()
    if reason:
        print(f"split_datagrams: network namespaces cannot be made: {reason}", file=sys.stderr)
        return 2
    try:
        extra = dict(kv.split("=", 1) for kv in args.env)
    except ValueError:
        print(f"split_datagrams: --env takes K=V pairs, got {args.env}", file=sys.stderr)
        return 2
    if not Path(args.scenario).is_file():
        print(f"split_datagrams: no scenario file {args.scenario}", file=sys.stderr)
        return 2
    domain = pick_domain_id()
    env = {k: v for k, v in os.environ.items() if k != "ROS_AUTOMATIC_DISCOVERY_RANGE"}
    env.update(extra)
    with tempfile.TemporaryDirectory(prefix="mrnav-datagrams-") as tmp, TwoHosts() as hosts:
        capture = Path(tmp) / "capture.json"
        sniffer = subprocess.Popen(hosts.command("a", [sys.executable, __file__, "--role", "sniff", hosts.links["a"],
                                                        str(capture)]), stdout=subprocess.PIPE, text=True)
        try:
            sniffer.stdout.readline()  # "ready": bound before any participant starts
            base = [sys.executable, "-m", "mrnav_sim.bringup", "--scenario", args.scenario, "--quiet", "--no-plots",
                    "--timeout", str(args.timeout), "--domain-id", str(domain), "--discovery", "subnet",
                    *([] if args.bag else ["--no-bag"])]
            print(f"split_datagrams: the mission over namespaces {hosts.names['a']} (planner, sim) and "
                  f"{hosts.names['b']} (controllers), domain {domain} ...", flush=True)
            launchers = {side: subprocess.Popen(hosts.command(side, [*base, "--out", f"{tmp}/{side}", "--only", only]),
                                                env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO)
                         for side, only in (("a", "planner,sim"), ("b", "controllers"))}
            codes = {side: p.wait() for side, p in launchers.items()}
        finally:
            sniffer.terminate()
            sniffer.wait(timeout=30)
        metrics_file = Path(tmp) / "a" / "metrics.json"
        metrics = json.loads(metrics_file.read_text()) if metrics_file.is_file() else {}
        print(f"exit codes {codes}; mission wall {metrics.get('wall_time_s', float('nan')):.2f} s; "
              f"load {os.getloadavg()[0]:.1f}")
        print("\n".join(report(json.loads(capture.read_text()), hosts.addresses)))
    return 0 if set(codes.values()) == {0} else 1


if __name__ == "__main__":
    sys.exit(main())
