# ROS 2 params-file of the gcs_bridge node (borea_ros/nodes/gcs_bridge.py): the vehicle's end of the authenticated
# ground-station link; only what differs from config/ros/common.yaml, which is read first (fields:
# borea_ros/nodes/gcs_bridge.py GcsBridgeParams). `borea run sim|hw --gcs-link tls/ADDR:PORT --gcs-certs DIR`
# sets listen and certs_dir. The link's numbers (timeouts, failsafe, roles) are config/gcs.yaml.
/**/gcs_bridge:  # in any namespace (rcl wildcard; a bare 'gcs_bridge:' is the root namespace's only)
  ros__parameters:
    realtime: true          # a radio link runs on the wall clock
    listen: ""              # tls/ADDR:PORT: the address of the vehicle's radio / Wi-Fi interface; "" = refuse to start
    certs_dir: certs        # ca.pem + vehicle.pem + vehicle.key from `borea certs` (keys mode 0600)
    identity: vehicle       # file stem of the vehicle's certificate in certs_dir
    link_config: ""         # "" = gcs.yaml of the config folder (config/gcs.yaml)
