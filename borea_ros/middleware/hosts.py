"""DDS configuration of a graph that spans hosts — **for trusted wired benches only**.

DDS here has no authentication (neither the Cyclone nor the Fast DDS wheel carries DDS Security): anyone
on the LAN who guesses the domain id joins the graph and can send setpoints, arm and disarm — even from
an address in no peer list (tests/test_gcs_link.py shows it). The vehicle's graph therefore ships
loopback-only (``cyclonedds.xml``, ``fastdds.xml``), and a ground station reaches it over the
authenticated Zenoh link (``borea_ros.gcs``: mutual TLS, an allow-list per certificate role). Use these
files only on a bench where every machine on the wire is yours (e.g. splitting the graph across two PCs
on a private cable, as tests/test_two_hosts.py does); never on Wi-Fi or a radio link.

For a graph over such a bench each host gets the same settings bound to its own address, with unicast
discovery to every host's address:

- Cyclone DDS (embedded backend): ``CYCLONEDDS_URI=file:///path/borea-hosts.xml`` from
  :func:`cyclonedds_hosts_xml` (``python -m borea_ros.middleware.hosts cyclonedds ADDR PEER...``);
- Fast DDS (rclpy backend): ``FASTRTPS_DEFAULT_PROFILES_FILE=/path/borea-hosts-fastdds.xml`` from
  :func:`fastdds_hosts_xml`.

Both use the port formula of DDSI-RTPS 2.5 §9.6.1.1 (``7400 + 250·domain`` + offsets, participant
indices 0..31 probed), so Cyclone and Fast DDS peers find each other across hosts too. Open those UDP
ports in the firewalls. docs/middleware.md ("Two machines") explains each setting; tests/test_two_hosts.py
flies the lockstep mission across two network namespaces joined by a veth pair with these files.
"""

from __future__ import annotations

import ipaddress
import sys
from collections.abc import Sequence
from xml.sax.saxutils import quoteattr

__all__ = ["BENCH_ONLY", "cyclonedds_hosts_xml", "fastdds_hosts_xml", "main"]

#: What ``main`` says on stderr with every file it writes.
BENCH_ONLY = ("borea hosts: WARNING: a multi-host DDS graph has no authentication; anyone on this network "
              "can command the vehicle. Trusted wired benches only; a ground station uses the TLS link "
              "(borea ... --via tls/HOST:PORT, docs/middleware.md).")
#: Participant indices probed on every peer (Cyclone MaxAutoParticipantIndex, Fast DDS
#: maxInitialPeersRange): ~10 participants per graph plus tools, as in the loopback files.
MAX_PARTICIPANTS = 32


def _check(address: str) -> str:
    try:
        return str(ipaddress.IPv4Address(address))
    except ValueError:
        raise ValueError(f"{address!r} is not an IPv4 address") from None


def _own_and_peers(address: str, peers: Sequence[str]) -> tuple[str, list[str]]:
    """``(own, all_peers)``: the checked own address and every host's address, own first, once each."""
    own = _check(address)
    return own, list(dict.fromkeys([own, *(_check(p) for p in peers)]))


def cyclonedds_hosts_xml(address: str, peers: Sequence[str]) -> str:
    """Cyclone DDS configuration of the host whose interface has ``address``; ``peers`` every host's
    address (this one included or not).

    Raises
    ------
    ValueError
        An address is not IPv4 (one line).
    """
    own, all_peers = _own_and_peers(address, peers)
    lines = "\n".join(f"        <Peer address={quoteattr(p)}/>" for p in all_peers)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- Borea GNC: Cyclone DDS for a graph across hosts (borea_ros/middleware/hosts.py).
     TRUSTED WIRED BENCHES ONLY: DDS is unauthenticated; a ground station uses the Zenoh TLS link. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces><NetworkInterface address={quoteattr(own)}/></Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>{MAX_PARTICIPANTS}</MaxAutoParticipantIndex>
      <Peers>
{lines}
      </Peers>
      <SPDPInterval>1s</SPDPInterval>
    </Discovery>
  </Domain>
</CycloneDDS>
"""


def fastdds_hosts_xml(address: str, peers: Sequence[str]) -> str:
    """Fast DDS profile (rmw_fastrtps_cpp) of the host whose interface has ``address``; see
    :func:`cyclonedds_hosts_xml`.

    Raises
    ------
    ValueError
        An address is not IPv4 (one line).
    """
    own, all_peers = _own_and_peers(address, peers)
    locators = "\n".join(f"          <locator><udpv4><address>{p}</address></udpv4></locator>"
                         for p in all_peers)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- Borea GNC: Fast DDS for a graph across hosts (borea_ros/middleware/hosts.py).
     TRUSTED WIRED BENCHES ONLY: DDS is unauthenticated; a ground station uses the Zenoh TLS link. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>borea_udp_lan</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>{MAX_PARTICIPANTS}</maxInitialPeersRange>
      <interfaceWhiteList><address>{own}</address></interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="borea_lan" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>borea_udp_lan</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <initialPeersList>
{locators}
        </initialPeersList>
        <discovery_config><leaseAnnouncement><sec>1</sec></leaseAnnouncement></discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="borea_writer" is_default_profile="true">
    <times><heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod></times>
  </data_writer>
</profiles>
"""


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m borea_ros.middleware.hosts {cyclonedds|fastdds} OWN_ADDRESS PEER...`` → XML on stdout."""
    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) < 2 or args[0] not in ("cyclonedds", "fastdds"):
        print("usage: python -m borea_ros.middleware.hosts {cyclonedds|fastdds} OWN_ADDRESS PEER...",
              file=sys.stderr)
        return 2
    make = cyclonedds_hosts_xml if args[0] == "cyclonedds" else fastdds_hosts_xml
    try:
        sys.stdout.write(make(args[1], args[2:]))
    except ValueError as exc:
        print(f"borea hosts: {exc}", file=sys.stderr)
        return 2
    print(BENCH_ONLY, file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
