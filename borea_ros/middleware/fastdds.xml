<?xml version="1.0" encoding="UTF-8"?>
<!--
  Borea GNC - Fast DDS (rmw_fastrtps_cpp, ROS 2 Jazzy rclpy) profile for a single-host node graph:
  loopback UDP only, unicast discovery. The rclpy counterpart of cyclonedds.xml (same peers, same ports).
  Loopback-only because DDS has no authentication here: a ground station uses the authenticated Zenoh
  link (borea_ros/gcs); multi-host DDS files (hosts.py) are for trusted wired benches only.

  Used by borea_ros.middleware.rclpy_backend unless FASTRTPS_DEFAULT_PROFILES_FILE or
  FASTDDS_DEFAULT_PROFILES_FILE is already set. Why each setting:
  - no builtin transports: Fast DDS's default SHM transport shares /dev/shm segments named by port
    across network namespaces (parallel test runs would open each other's ports), and its default
    discovery is multicast (239.255.0.1), which a namespace with only `lo` cannot route;
  - UDPv4 on 127.0.0.1 only: the graph never leaves the host (docs/middleware.md: two hosts);
  - initial peers 127.0.0.1, probing participant ids 0..31 (maxInitialPeersRange): the Fast DDS peers
    and the embedded Cyclone DDS participants (MaxAutoParticipantIndex 32, same port formula
    7400 + 250 d + 10 + 2 i, DDSI-RTPS 2.5 section 9.6.1.1) find each other by unicast;
  - 1 s participant announcements (Cyclone's SPDPInterval) so a late joiner is matched within ~1 s;
  - writers' heartbeat period 100 ms (Cyclone's default; Fast DDS's is 3 s): a sample a slow reader
    missed (a UDP datagram dropped by a full socket buffer) is repaired before the keep-last history
    (depth 100 = 25 lockstep ticks of IMU) moves past it, and before the end-of-run drain gives up.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>borea_udp_loopback</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>32</maxInitialPeersRange>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="borea_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>borea_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <initialPeersList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </initialPeersList>
        <discovery_config>
          <leaseAnnouncement>
            <sec>1</sec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="borea_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
