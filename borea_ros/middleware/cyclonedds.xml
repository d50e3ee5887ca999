<?xml version="1.0" encoding="UTF-8"?>
<!--
  Borea GNC - Cyclone DDS configuration for a single-host node graph (loopback, unicast discovery).
  The vehicle's graph is loopback-only: DDS has no authentication here, so nothing of it may reach a LAN.
  A ground station reaches the vehicle over the authenticated Zenoh link (borea_ros/gcs, gcs_bridge node);
  multi-host DDS files (borea_ros/middleware/hosts.py) are for trusted wired benches only.

  Used by borea_ros.middleware.dds unless CYCLONEDDS_URI is already set. Source of each setting:
  /work/shared/notes/middleware.md (measured: this set discovers Cyclone C, Cyclone Python and
  Fast DDS peers on loopback) and docs/middleware.md (two-machine variant).
  Applies to every domain id (ROS_DOMAIN_ID / - -domain-id select the domain; ports are
  7400 + 250 * domain + offsets, DDSI-RTPS 2.5 section 9.6.1.1).
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <!-- Loopback only: the graph never leaves the host (companion computer or laptop). -->
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <!-- No multicast on lo; discovery is unicast to the peer list below. -->
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <!-- Each participant takes the lowest free index; its unicast ports follow from it. -->
      <ParticipantIndex>auto</ParticipantIndex>
      <!-- Peers are probed at indices 0..MaxAutoParticipantIndex: the graph has ~10 participants
           (8 nodes + recorder + CLI tools); 32 leaves room for tests and tools running alongside.
           Highest port then 7400 + 250*232 + 10 + 2*32 = 65474 < 65535. -->
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="localhost"/>
      </Peers>
      <!-- 1 s participant announcements: a late-joining Fast DDS peer is matched within ~1 s
           (without it, not within 10 s; measured, see middleware notes). -->
      <SPDPInterval>1s</SPDPInterval>
    </Discovery>
  </Domain>
</CycloneDDS>
