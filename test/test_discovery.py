"""Discovery by ROS 2 Jazzy's conventions (runtime/discovery.py): the Cyclone configuration of each range as
rmw_cyclonedds makes it, what Cyclone itself accepts, the user's own configuration left alone, bad values refused."""

import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from uav_morl.runtime import discovery as d


def parsed(config: str) -> ET.Element:
    return ET.fromstring(config).find("Domain")


def test_localhost_is_loopback_only_unicast_and_re_announces_often():
    domain = parsed(d.cyclone_config("LOCALHOST", []))
    assert domain.find("General/Interfaces/NetworkInterface").get("name") == "lo"
    assert domain.findtext("General/AllowMulticast") == "false"
    assert [p.get("address") for p in domain.findall("Discovery/Peers/Peer")] == ["127.0.0.1"]
    assert domain.findtext("Discovery/SPDPInterval") == d.SPDP_INTERVAL
    assert domain.findtext("Discovery/MaxAutoParticipantIndex") == "32"


def test_localhost_with_static_peers_reaches_them_beyond_loopback():
    domain = parsed(d.cyclone_config("LOCALHOST", ["192.168.0.7", "robot.local"]))
    assert domain.find("General/Interfaces") is None               # the interface that reaches the peers
    assert [p.get("address") for p in domain.findall("Discovery/Peers/Peer")] == ["127.0.0.1", "192.168.0.7",
                                                                                  "robot.local"]


def test_subnet_keeps_multicast_and_adds_static_peers():
    domain = parsed(d.cyclone_config("SUBNET", ["10.0.0.2"]))
    assert domain.find("General/AllowMulticast") is None and domain.find("General/Interfaces") is None
    assert [p.get("address") for p in domain.findall("Discovery/Peers/Peer")] == ["10.0.0.2"]
    assert d.cyclone_config("SUBNET", []).count("<Peers>") == 0


def test_off_discovers_nothing_and_system_default_leaves_cyclone_alone(capsys):
    domain = parsed(d.cyclone_config("OFF", ["10.0.0.2"]))
    assert domain.findtext("Discovery/ParticipantIndex") == "none"
    assert domain.findtext("Discovery/Tag") == f"ros_discovery_off_{os.getpid()}"
    assert domain.find("Discovery/Peers") is None
    assert d.cyclone_config("SYSTEM_DEFAULT", ["10.0.0.2"]) is None
    assert capsys.readouterr().err.count("ROS_STATIC_PEERS (10.0.0.2) ignored") == 2


def test_the_environment_is_read_as_rcl_reads_it():
    assert d.discovery_range({}) == "LOCALHOST"                  # this project's default (rcl's is SUBNET)
    assert d.discovery_range({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}) == "SUBNET"
    assert d.discovery_range({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_LOCALHOST_ONLY": "1"}) == "LOCALHOST"
    assert d.static_peers({"ROS_STATIC_PEERS": "a.local; 10.0.0.2;;"}) == ["a.local", "10.0.0.2"]
    assert d.domain_id({}) == 0 and d.domain_id({"ROS_DOMAIN_ID": "232"}) == 232
    for bad in ("233", "-1", "seven", "1.5"):
        with pytest.raises(d.DiscoveryError, match=f"ROS_DOMAIN_ID must be an integer in 0..232, got '{bad}'"):
            d.domain_id({"ROS_DOMAIN_ID": bad})
    with pytest.raises(d.DiscoveryError, match="must be one of LOCALHOST, SUBNET, OFF, SYSTEM_DEFAULT .*'localhost'"):
        d.discovery_range({"ROS_AUTOMATIC_DISCOVERY_RANGE": "localhost"})


@pytest.mark.parametrize("range_, peers", [("LOCALHOST", []), ("LOCALHOST", ["127.0.0.2"]), ("OFF", [])])
def test_cyclone_accepts_each_configuration(range_, peers):
    """A configuration Cyclone refused would only show when a participant is made: make one with each (SUBNET's
    not, whose participant would announce itself on the network)."""
    code = ("import sys; from cyclonedds.domain import Domain, DomainParticipant; "
            "Domain(197, sys.argv[1]); DomainParticipant(197); print('ok')")
    env = {k: v for k, v in os.environ.items() if k != "CYCLONEDDS_URI"}
    run = subprocess.run([sys.executable, "-c", code, d.cyclone_config(range_, peers)], env=env,
                         capture_output=True, text=True, timeout=60)
    assert run.stdout.strip() == "ok", run.stderr


def test_the_users_cyclonedds_uri_is_left_alone(monkeypatch):
    monkeypatch.setattr(d, "_generated", None)
    monkeypatch.setenv("CYCLONEDDS_URI", "file:///etc/my_cyclone.xml")
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    d.configure_cyclone()
    assert os.environ["CYCLONEDDS_URI"] == "file:///etc/my_cyclone.xml"


def test_a_generated_configuration_follows_the_range_when_it_changes(monkeypatch):
    monkeypatch.setattr(d, "_generated", None)
    monkeypatch.delenv("CYCLONEDDS_URI", raising=False)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    d.configure_cyclone()
    assert "<NetworkInterface name=\"lo\"/>" in os.environ["CYCLONEDDS_URI"]
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SYSTEM_DEFAULT")
    d.configure_cyclone()
    assert "CYCLONEDDS_URI" not in os.environ


def test_fast_dds_gets_the_short_announcement_unless_the_user_has_a_profile(monkeypatch):
    for var in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    d.configure_fastdds()
    profile = ET.parse(os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"]).getroot()
    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    assert profile.find(".//f:leaseAnnouncement/f:nanosec", ns).text == "500000000"
    monkeypatch.setenv("FASTRTPS_DEFAULT_PROFILES_FILE", "/etc/mine.xml")
    d.configure_fastdds()
    assert os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/etc/mine.xml"


def test_a_graph_passes_its_range_on_to_rclpy_nodes():
    assert d.graph_environment({})["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert d.graph_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"


def test_a_reader_matched_while_the_readers_are_counted_is_counted_again():
    from uav_morl.runtime.dds import matched_readers

    class Writer:                    # cyclonedds-python, when a reader matches between its two calls
        calls = 0

        def get_matched_subscriptions(self):
            self.calls += 1
            if self.calls < 3:
                raise IndexError("invalid index")
            return [11, 12]

    writer = Writer()
    assert matched_readers(writer) == 2 and writer.calls == 3


def test_a_writer_matched_while_the_writers_are_counted_is_counted_again():
    from uav_morl.runtime.dds import matched_writers

    class Reader:                    # the same race on the reader's side
        calls = 0

        def get_matched_publications(self):
            self.calls += 1
            if self.calls < 2:
                raise IndexError("invalid index")
            return [21]

    reader = Reader()
    assert matched_writers(reader) == 1 and reader.calls == 2
