# ROS 2 params-file of the mavlink_bridge node (borea_ros/nodes/mavlink_bridge.py): only what differs from
# config/ros/common.yaml, which is read first (fields: borea_ros/mavlink/bridge_params.py BridgeParams).
# `borea run hw` overrides mavlink_url, signing_key, config_dir with -p key:=value. The MAVLink contract's
# numbers (ids, timeouts, streams) are config/mavlink.yaml.
mavlink_bridge:
  ros__parameters:
    realtime: true          # hardware is wall-clock by nature
    # --- bridge (borea_ros/mavlink/bridge_params.py BridgeParams) ---
    mavlink_url: "udpin:127.0.0.1:14550"   # pymavlink-style URL; 14550 = the conventional MAVLink GCS/companion UDP port
    signing_key: ""         # path of the 32-byte MAVLink 2 signing key file; "" = unsigned link
    mavlink_config: ""      # "" = config/mavlink.yaml (ids, supervision timeouts, stream intervals)
    poll_period_s: 0.02     # longest wait of the MAVLink loop without input: one control step (Table 2, 20 ms),
                            # bounds the arm-request and heartbeat-timer latency; input wakes it at once
