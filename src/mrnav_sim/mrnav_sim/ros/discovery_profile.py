"""A Fast DDS profile that lets every DDS participant on this host find every other one (``LOCALHOST``).

Why: with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` rmw_fastrtps (Jazzy) turns multicast discovery off
and gives each participant one initial peer, ``127.0.0.1`` without a port, on a UDP transport with
``maxInitialPeersRange = 32``: a participant announces itself by unicast to the discovery ports of the
participant slots 0 to 31 of its domain only. Each process is one participant and takes the first free
slot (the first free pair of UDP ports ``7410 + 250 domain + 2 slot`` and ``+ 1``). Two participants
therefore find each other only if at least one of them sits in a slot below 32 (the one above announces
to it, it answers): with ``--compose none`` and 50 robots (53 processes) the participants of slots 32 and
up never met, and the controllers among them never received the plan of a planner that had started last
(slot 52). Measured, not read: see docs/scale.md, "Where the time goes with many robots".

The fix: an XML profile, passed to the processes as ``FASTRTPS_DEFAULT_PROFILES_FILE`` (the name Fast
DDS 2.14, the Jazzy wheels' version, reads), whose default participant profile lists ``127.0.0.1`` with
the explicit discovery port of every slot up to :func:`slots_needed`; rmw_fastrtps loads it and then adds
its own peers (``127.0.0.1`` for slots 0 to 31 and ``ROS_STATIC_PEERS``) to that list, so both stay in
force. A user's own profile file is combined with it (:func:`merge_peers`), never silently replaced.

Pure functions: no rclpy, no files read or written here except by :func:`occupied_slots` (``/proc``).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Iterable, Mapping

RMW_LOCALHOST_RANGE = 32
"""Participant slots rmw_fastrtps (Jazzy) announces to on ``127.0.0.1`` in ``LOCALHOST`` (its ``maxInitialPeersRange``)."""

MAX_SLOTS = 120
"""Slots whose two UDP ports stay inside the domain's 250 ports (``10 + 2 slot + 1 < 250``): beyond, a
participant's ports are those of the next domain's first slots."""

SPARE_SLOTS = 16
"""Slots listed beyond those in use and those the launcher starts: tools that join later (``ros2`` and its
daemon, ``mrnav-topic``, a test's observer) take the next free slots and are then announced to."""

XMLNS = "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"
PROFILE_NAME = "mrnav_localhost_discovery"
ENV_FILE = "FASTRTPS_DEFAULT_PROFILES_FILE"
ENV_FILE_V3 = "FASTDDS_DEFAULT_PROFILES_FILE"   # Fast DDS 3's name (ignored by 2.14, still the user's intent)
SWITCH = "MRNAV_DISCOVERY_PROFILE"              # "0": no profile (to show what it fixes)
CWD_FILE = "DEFAULT_FASTRTPS_PROFILES.xml"      # loaded from the working directory unless SKIP_DEFAULT_XML_FILE=1


def slots_below_port_limit(domain_id: int) -> int:
    """How many slots of ``domain_id`` have both UDP ports (:func:`discovery_port` and the next) below 65536, at most
    :data:`MAX_SLOTS` (on domain 232, the highest the launcher takes, 63: beyond, a participant has no port)."""
    return max(0, min(MAX_SLOTS, (65535 - 1 - discovery_port(domain_id, 0)) // 2 + 1))


def discovery_port(domain_id: int, slot: int) -> int:
    """The metatraffic (discovery) unicast UDP port of participant ``slot`` on ``domain_id`` (RTPS 9.6.1.1)."""
    return 7400 + 250 * domain_id + 10 + 2 * slot


def slots_needed(participants: int, occupied: int = 0, spare: int = SPARE_SLOTS) -> int:
    """How many slots (0 to N - 1) the peer list must cover, at most :data:`MAX_SLOTS`.

    Parameters
    ----------
    participants : the DDS participants the launcher brings (itself and every process it starts).
    occupied : one more than the highest slot already in use on the domain when it starts (0: none).
    spare : slots for participants that join later.
    """
    if participants < 0 or occupied < 0 or spare < 0:
        raise ValueError("participants, occupied and spare must be >= 0")
    return min(MAX_SLOTS, occupied + participants + spare)


def occupied_slots(domain_id: int, proc_net: Iterable[str] = ("/proc/net/udp", "/proc/net/udp6")) -> int:
    """One more than the highest participant slot of ``domain_id`` in use on this host (0: none).

    A slot is in use when both its ports are bound (a participant binds its discovery port and the user-data
    port after it; a lone port is some other socket: the high slots of domains above 99 lie in Linux's
    ephemeral range, 32768 and up, where any process's sending sockets land). Reads the kernel's UDP socket
    tables (``local_address`` ``ADDR:PORT`` in hex); a missing table counts as empty.
    """
    low, high = discovery_port(domain_id, 0), discovery_port(domain_id, MAX_SLOTS)
    bound = set()
    for table in proc_net:
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if len(fields) >= 2 and ":" in fields[1]:
                bound.add(int(fields[1].rsplit(":", 1)[1], 16))
    slots = [(port - low) // 2 for port in bound if low <= port < high and (port - low) % 2 == 0 and port + 1 in bound]
    return max(slots, default=-1) + 1


def _peer_locators(parent: ET.Element, ns: str, domain_id: int, slots: int) -> None:
    for slot in range(slots):
        udp = ET.SubElement(ET.SubElement(parent, f"{ns}locator"), f"{ns}udpv4")
        ET.SubElement(udp, f"{ns}address").text = "127.0.0.1"
        ET.SubElement(udp, f"{ns}port").text = str(discovery_port(domain_id, slot))


def _participant(ns: str, domain_id: int, slots: int) -> ET.Element:
    part = ET.Element(f"{ns}participant", {"profile_name": PROFILE_NAME, "is_default_profile": "true"})
    builtin = ET.SubElement(ET.SubElement(part, f"{ns}rtps"), f"{ns}builtin")
    _peer_locators(ET.SubElement(builtin, f"{ns}initialPeersList"), ns, domain_id, slots)
    return part


def _text(root: ET.Element, ns_uri: str) -> str:
    ET.register_namespace("", ns_uri)   # Fast DDS matches element names literally: no "ns0:" prefixes
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8" ?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def profile_xml(domain_id: int, slots: int) -> str:
    """The XML text of a profile whose default participant has ``127.0.0.1`` peers for slots 0 to ``slots`` - 1."""
    if not 0 < slots <= MAX_SLOTS:
        raise ValueError(f"slots must be in 1..{MAX_SLOTS}, got {slots}")
    root = ET.Element(f"{{{XMLNS}}}profiles")
    root.append(_participant(f"{{{XMLNS}}}", domain_id, slots))
    return _text(root, XMLNS)


def merge_peers(user_xml: str, domain_id: int, slots: int) -> tuple[str, str]:
    """The user's profile text with the local peers added; returns ``(xml, what was done)``.

    The peers go into the user's default participant profile (``is_default_profile="true"``: the one rmw
    uses), at the end of its ``rtps/builtin/initialPeersList`` (made if missing); without a default
    participant profile, this module's one is added as the default. Everything else is kept.

    Raises
    ------
    ValueError
        The text is not XML, or has no ``profiles`` element (neither the root nor ``dds/profiles``).
    """
    try:
        root = ET.fromstring(user_xml)
    except ET.ParseError as exc:
        raise ValueError(f"not a readable XML file ({exc})") from None
    ns_uri = root.tag[1:].split("}")[0] if root.tag.startswith("{") else ""
    ns = f"{{{ns_uri}}}" if ns_uri else ""
    profiles = root if root.tag == f"{ns}profiles" else root.find(f"{ns}profiles")
    if profiles is None:
        raise ValueError("no <profiles> element (Fast DDS reads <profiles> or <dds><profiles>)")
    default = next((p for p in profiles.findall(f"{ns}participant")
                    if p.get("is_default_profile", "").lower() == "true"), None)
    if default is None:
        profiles.append(_participant(ns, domain_id, slots))
        done = f"added the participant profile '{PROFILE_NAME}' as the default (the file had none)"
    else:
        node = default
        for tag in ("rtps", "builtin", "initialPeersList"):
            node = node.find(f"{ns}{tag}") if node.find(f"{ns}{tag}") is not None else ET.SubElement(node, f"{ns}{tag}")
        _peer_locators(node, ns, domain_id, slots)
        done = f"added the peers to its default participant profile '{default.get('profile_name', '?')}'"
    return _text(root, ns_uri), done


def user_profile_files(env: Mapping[str, str], cwd: Path) -> list[tuple[str, Path]]:
    """The Fast DDS profile files a process started with ``env`` in ``cwd`` would be configured by: ``(how, path)``.

    ``FASTRTPS_DEFAULT_PROFILES_FILE`` (else Fast DDS 3's ``FASTDDS_DEFAULT_PROFILES_FILE``) and
    ``DEFAULT_FASTRTPS_PROFILES.xml`` in ``cwd`` unless ``SKIP_DEFAULT_XML_FILE=1``.
    """
    out = []
    for var in (ENV_FILE, ENV_FILE_V3):
        if env.get(var):
            out.append((var, Path(env[var])))
            break
    if env.get("SKIP_DEFAULT_XML_FILE") != "1" and (Path(cwd) / CWD_FILE).is_file():
        out.append((f"{CWD_FILE} in the working directory", Path(cwd) / CWD_FILE))
    return out


def discovery_profile(domain_id: int, participants: int, occupied: int, env: Mapping[str, str], cwd: Path,
                      path: Path) -> tuple[dict, list[str]]:
    """Decide, and write to ``path`` when needed, the profile for a launcher's processes.

    Parameters
    ----------
    domain_id : the run's ROS domain.
    participants : the launcher's own participant plus every process it starts.
    occupied : :func:`occupied_slots` of the domain before anything is started.
    env : the environment the processes get (``ROS_AUTOMATIC_DISCOVERY_RANGE`` decides).
    cwd : their working directory (for ``DEFAULT_FASTRTPS_PROFILES.xml``).
    path : where to write the profile.

    Returns
    -------
    (environment updates for the launcher and its processes, lines for the launcher to print). Nothing is
    done outside ``LOCALHOST`` (``SUBNET`` discovers by multicast) or when rmw's 32 slots cover every slot
    needed. ``MRNAV_DISCOVERY_PROFILE=0`` in ``env`` turns it off (to compare; the launcher says so).
    """
    if (env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "").upper() != "LOCALHOST":
        return {}, []
    slots = slots_needed(participants, occupied)
    if slots <= RMW_LOCALHOST_RANGE:
        return {}, []
    if env.get(SWITCH) == "0":
        return {}, [f"mrnav: note: {SWITCH}=0: no local discovery peers beyond rmw's {RMW_LOCALHOST_RANGE} slots "
                    f"({slots} needed): participants of slots {RMW_LOCALHOST_RANGE} and up may never meet"]
    why = (f"{slots} discovery slots needed on domain {domain_id} ({participants} DDS participants of this run, "
           f"{occupied} slot(s) already in use, {SPARE_SLOTS} spare for participants that join later): more than the "
           f"{RMW_LOCALHOST_RANGE} that rmw_fastrtps announces to in LOCALHOST")
    fit = slots_below_port_limit(domain_id)
    if slots > fit:  # a high domain: the last slots' ports would be above 65535
        why += (f"; domain {domain_id} has only {fit} slots with ports below 65536, so only those are listed "
                f"(participants beyond slot {fit - 1} cannot start; a lower --domain-id has {MAX_SLOTS})")
        slots = fit
    users = user_profile_files(env, cwd)
    if len(users) > 1:
        return {}, [f"mrnav: note: {why}, but this run has two Fast DDS profile files of yours "
                    f"({'; '.join(f'{how}: {p}' for how, p in users)}), which the launcher does not combine: "
                    f"discovery may not complete; give one file's default participant profile "
                    f"127.0.0.1 peers on ports {discovery_port(domain_id, 0)} to {discovery_port(domain_id, slots - 1)} "
                    f"(every second port), or use --compose all"]
    updates = {ENV_FILE: str(path)}
    if not users:
        Path(path).write_text(profile_xml(domain_id, slots))
        return updates, [f"mrnav: {why}: local discovery peers for slots 0 to {slots - 1} in {path} "
                         f"({ENV_FILE} of this run's processes)"]
    how, user_path = users[0]
    try:
        text, done = merge_peers(Path(user_path).read_text(), domain_id, slots)
    except (OSError, ValueError) as exc:
        return {}, [f"mrnav: note: {why}, but your Fast DDS profile ({how}: {user_path}) could not be combined "
                    f"with local discovery peers ({exc}); it is used as it is and discovery may not complete"]
    Path(path).write_text(text)
    if how.startswith(CWD_FILE):
        updates["SKIP_DEFAULT_XML_FILE"] = "1"   # the combined copy replaces it (else it would be loaded after ours)
    return updates, [f"mrnav: {why}: combined your Fast DDS profile ({how}: {user_path}) with local discovery "
                     f"peers for slots 0 to {slots - 1} into {path}: {done}; this run's processes use the "
                     f"combined copy ({ENV_FILE}), your file is unchanged"]
