"""The Fast DDS profile that widens LOCALHOST discovery beyond rmw_fastrtps's 32 participant slots (pure parts)."""
from __future__ import annotations

import socket
from pathlib import Path
import xml.etree.ElementTree as ET

import pytest

from mrnav_sim.ros import discovery_profile as dp

NS = f"{{{dp.XMLNS}}}"


def _ports(xml_text: str, participant: str) -> list[tuple[str, int]]:
    """(address, port) of every initial peer of the participant profile named ``participant``."""
    root = ET.fromstring(xml_text)
    ns = root.tag[: root.tag.index("}") + 1] if root.tag.startswith("{") else ""
    part = next(p for p in root.iter(f"{ns}participant") if p.get("profile_name") == participant)
    out = []
    for loc in part.iter(f"{ns}locator"):
        port = loc.find(f"{ns}udpv4/{ns}port")
        out.append((loc.find(f"{ns}udpv4/{ns}address").text, int(port.text) if port is not None else 0))
    return out


def test_discovery_port_is_the_rtps_well_known_unicast_port():
    # RTPS 9.6.1.1: PB 7400 + DG 250 * domain + d1 10 + PG 2 * participant id.
    assert dp.discovery_port(0, 0) == 7410
    assert dp.discovery_port(42, 3) == 7400 + 250 * 42 + 10 + 2 * 3 == 17916
    # The last slot's user port (discovery + 1) is still inside the domain's 250 ports.
    assert dp.discovery_port(7, dp.MAX_SLOTS - 1) + 1 < 7400 + 250 * 8


def test_slots_needed_adds_up_and_stays_inside_the_domain():
    assert dp.slots_needed(53, occupied=0, spare=16) == 69
    assert dp.slots_needed(6, occupied=32, spare=16) == 54
    assert dp.slots_needed(103, occupied=10) == dp.MAX_SLOTS
    with pytest.raises(ValueError):
        dp.slots_needed(-1)


def test_profile_lists_every_slot_on_localhost_in_a_default_participant_profile():
    text = dp.profile_xml(domain_id=17, slots=69)
    root = ET.fromstring(text)
    assert root.tag == f"{NS}profiles"
    part = root.find(f"{NS}participant")
    assert part.get("is_default_profile") == "true"          # the profile rmw_fastrtps starts from
    peers = _ports(text, dp.PROFILE_NAME)
    assert peers == [("127.0.0.1", dp.discovery_port(17, i)) for i in range(69)]
    assert "ns0:" not in text and '<profiles xmlns="' in text  # Fast DDS matches tag names literally
    for bad in (0, dp.MAX_SLOTS + 1):
        with pytest.raises(ValueError):
            dp.profile_xml(17, bad)


USER_PROFILE = f"""<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="{dp.XMLNS}">
  <profiles>
    <transport_descriptors><transport_descriptor><transport_id>udp</transport_id><type>UDPv4</type>
    </transport_descriptor></transport_descriptors>
    <participant profile_name="other"><rtps><name>not default</name></rtps></participant>
    <participant profile_name="mine" is_default_profile="true">
      <rtps>
        <name>my participant</name>
        <builtin>
          <initialPeersList>
            <locator><udpv4><address>10.0.0.2</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
"""


def test_merge_appends_the_peers_to_the_users_default_profile_and_keeps_the_rest():
    text, done = dp.merge_peers(USER_PROFILE, domain_id=5, slots=40)
    assert "'mine'" in done
    peers = _ports(text, "mine")
    assert peers[0] == ("10.0.0.2", 0)                          # the user's peer (no port) stays first
    assert peers[1:] == [("127.0.0.1", dp.discovery_port(5, i)) for i in range(40)]
    root = ET.fromstring(text)
    assert root.find(f"{NS}profiles/{NS}transport_descriptors") is not None
    assert root.find(f"{NS}profiles/{NS}participant[@profile_name='mine']/{NS}rtps/{NS}name").text == "my participant"
    assert _ports(text, "other") == []                         # only the default profile is changed
    assert "ns0:" not in text


def test_merge_adds_a_default_profile_where_the_user_has_none():
    user = f'<profiles xmlns="{dp.XMLNS}"><participant profile_name="named"><rtps/></participant></profiles>'
    text, done = dp.merge_peers(user, domain_id=5, slots=33)
    assert "added the participant profile" in done
    assert len(_ports(text, dp.PROFILE_NAME)) == 33
    assert ET.fromstring(text).find(f"{NS}participant[@profile_name='named']") is not None
    plain, _ = dp.merge_peers('<profiles><participant profile_name="p" is_default_profile="true"/></profiles>', 5, 33)
    assert len(_ports(plain, "p")) == 33                        # a file without the namespace stays without


@pytest.mark.parametrize("text", ["<profiles><oops></profiles>", "<other/>", ""])
def test_merge_refuses_what_is_not_a_profile_file(text):
    with pytest.raises(ValueError):
        dp.merge_peers(text, 5, 33)


def test_user_profile_files(tmp_path):
    (tmp_path / dp.CWD_FILE).write_text("<profiles/>")
    assert dp.user_profile_files({}, tmp_path) == [(f"{dp.CWD_FILE} in the working directory", tmp_path / dp.CWD_FILE)]
    assert dp.user_profile_files({"SKIP_DEFAULT_XML_FILE": "1"}, tmp_path) == []
    env = {dp.ENV_FILE: "/a.xml", dp.ENV_FILE_V3: "/b.xml", "SKIP_DEFAULT_XML_FILE": "1"}
    assert dp.user_profile_files(env, tmp_path) == [(dp.ENV_FILE, Path("/a.xml"))]
    assert dp.user_profile_files({dp.ENV_FILE_V3: "/b.xml"}, tmp_path / "none")[0][0] == dp.ENV_FILE_V3


LOCAL = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


def test_decision_nothing_when_rmw_covers_it_or_discovery_is_by_multicast(tmp_path):
    path = tmp_path / "p.xml"
    assert dp.discovery_profile(9, 6, 0, LOCAL, tmp_path, path) == ({}, [])          # 22 slots: rmw's 32 do
    assert dp.discovery_profile(9, 53, 0, {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}, tmp_path, path) == ({}, [])
    assert not path.exists()
    updates, notes = dp.discovery_profile(9, 53, 0, {**LOCAL, dp.SWITCH: "0"}, tmp_path, path)
    assert updates == {} and "MRNAV_DISCOVERY_PROFILE=0" in notes[0] and not path.exists()


def test_decision_writes_the_profile_for_many_participants_or_occupied_slots(tmp_path):
    path = tmp_path / "p.xml"
    updates, notes = dp.discovery_profile(9, 53, 0, LOCAL, tmp_path, path)
    assert updates == {dp.ENV_FILE: str(path)}
    assert len(_ports(path.read_text(), dp.PROFILE_NAME)) == 69 and "slots 0 to 68" in notes[0]
    updates, _ = dp.discovery_profile(9, 6, 32, LOCAL, tmp_path, path)               # few, but above slot 31
    assert updates and len(_ports(path.read_text(), dp.PROFILE_NAME)) == 54


def test_on_the_highest_domains_only_the_slots_with_ports_below_65536_are_listed(tmp_path):
    path = tmp_path / "p.xml"
    assert dp.slots_below_port_limit(231) == dp.MAX_SLOTS and dp.slots_below_port_limit(232) == 63
    assert dp.discovery_port(232, 62) + 1 == 65535  # the last slot whose pair of ports fits
    _, notes = dp.discovery_profile(232, 70, 0, LOCAL, tmp_path, path)  # 86 slots needed
    ports = _ports(path.read_text(), dp.PROFILE_NAME)
    assert len(ports) == 63 and max(port for _, port in ports) == 65534
    assert "86 discovery slots needed on domain 232" in notes[0] and "only 63 slots with ports below 65536" in notes[0]
    _, notes = dp.discovery_profile(231, 70, 0, LOCAL, tmp_path, path)
    assert len(_ports(path.read_text(), dp.PROFILE_NAME)) == 86 and "below 65536" not in notes[0]


def test_decision_combines_a_users_profile_and_says_so(tmp_path):
    user = tmp_path / "user.xml"
    user.write_text(USER_PROFILE)
    path = tmp_path / "p.xml"
    updates, notes = dp.discovery_profile(9, 53, 0, {**LOCAL, dp.ENV_FILE: str(user)}, tmp_path, path)
    assert updates == {dp.ENV_FILE: str(path)}
    assert "combined your Fast DDS profile" in notes[0] and str(user) in notes[0]
    assert user.read_text() == USER_PROFILE                                          # theirs is unchanged
    assert _ports(path.read_text(), "mine")[0][0] == "10.0.0.2" and len(_ports(path.read_text(), "mine")) == 70
    # The working directory's default file: combined, and skipped by the processes (the copy replaces it).
    (tmp_path / dp.CWD_FILE).write_text(USER_PROFILE)
    updates, notes = dp.discovery_profile(9, 53, 0, LOCAL, tmp_path, path)
    assert updates == {dp.ENV_FILE: str(path), "SKIP_DEFAULT_XML_FILE": "1"}
    # Two files of the user's, or one that is not a profile: left alone, and said.
    updates, notes = dp.discovery_profile(9, 53, 0, {**LOCAL, dp.ENV_FILE: str(user)}, tmp_path, path)
    assert updates == {} and "two Fast DDS profile files" in notes[0]
    user.write_text("not xml")
    updates, notes = dp.discovery_profile(9, 53, 0, {**LOCAL, dp.ENV_FILE: str(user), "SKIP_DEFAULT_XML_FILE": "1"},
                                          tmp_path, path)
    assert updates == {} and "could not be combined" in notes[0]


def test_occupied_slots_reads_the_kernels_udp_table(tmp_path, ros_domain_id):
    table = tmp_path / "udp"
    port = dp.discovery_port(3, 40)
    table.write_text("  sl  local_address rem_address   st\n"
                     f"   0: 0100007F:{port:04X} 00000000:0000 07\n"
                     f"   1: 00000000:{port + 1:04X} 00000000:0000 07\n"          # slot 40: both its ports
                     f"   2: 00000000:{dp.discovery_port(3, 60):04X} 00000000:0000 07\n"   # a lone port: no slot
                     f"   3: 00000000:{dp.discovery_port(3, 70) + 1:04X} 00000000:0000 07\n"
                     f"   4: 00000000:{dp.discovery_port(4, 0):04X} 00000000:0000 07\n")  # another domain
    assert dp.occupied_slots(3, [str(table), str(tmp_path / "missing")]) == 41
    assert dp.occupied_slots(5, [str(table)]) == 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as disc, socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as user:
        # and the real table, on this module's own domain
        assert dp.occupied_slots(ros_domain_id) < 7
        disc.bind(("127.0.0.1", dp.discovery_port(ros_domain_id, 7)))
        assert dp.occupied_slots(ros_domain_id) < 7
        user.bind(("127.0.0.1", dp.discovery_port(ros_domain_id, 7) + 1))
        assert dp.occupied_slots(ros_domain_id) == 8
