# ROS 2 params-file of the mavlink_bridge node (borea_ros/nodes/mavlink_bridge.py): only what differs from
# config/ros/common.yaml, which is read first (fields: borea_ros/mavlink/bridge_params.py BridgeParams).
# `borea run hw` overrides mavlink_url, signing_key, config_dir with -p key:=value. The MAVLink contract's
# numbers (ids, timeouts, streams) are config/mavlink.yaml.
/**/mavlink_bridge:  # in any namespace (rcl wildcard; a bare 'mavlink_bridge:' is the root namespace's only)
  ros__parameters:
    realtime: true          # hardware is wall-clock by nature
    # --- bridge (borea_ros/mavlink/bridge_params.py BridgeParams) ---
    mavlink_url: "udpin:127.0.0.1:14540"   # pymavlink-style URL; 14540 = the offboard-API port (PX4's
                            # onboard/MAVSDK link), not QGroundControl's 14550: a GCS on the same host
                            # must not receive (or send) our rotor link
    signing_key: ""         # path of the 32-byte MAVLink 2 signing key file; "" = unsigned link
    insecure: false         # an unsigned link on a non-loopback address is refused unless this is true
    mavlink_config: ""      # "" = config/mavlink.yaml (ids, supervision timeouts, stream intervals)
    tlog: ""                # raw link recording (.tlog, pymavlink-readable); `borea run hw` sets <out>/mavlink.tlog
    poll_period_s: 0.02     # longest wait of the MAVLink loop without input: one control step (Table 2, 20 ms),
                            # bounds the arm-request and heartbeat-timer latency; input wakes it at once
