# The authenticated ground-station link (borea_ros/gcs, docs/middleware.md "Two machines"): read by the vehicle's
# gcs_bridge node and by the ground side (`borea setpoint/arm/disarm/topics/echo/gcs --via ...`).
# Fields: borea_ros/gcs/config.py. What crosses the link, which way, for which role: borea_msgs_schema/gcs_link.py.
link:
  key_prefix: borea/vehicle   # Zenoh keys <prefix>/<ROS topic>; one prefix per vehicle when several share a LAN
  port: 7447                  # Zenoh's default port (zenohd listens on 7447)
  heartbeat_period_s: 0.2     # ground station -> vehicle, 5 Hz: a loss is seen after a few missed beats
  link_timeout_s: 1.5         # no heartbeat for this long = link lost; 7 beats, so a ~1 s Wi-Fi roam or radio
                              # retry burst passes without a failsafe
  lease_s: 3.0                # Zenoh transport lease (its default 10 s): a dead session is dropped 3 s after the
                              # last sign of life on both ends, so a reconnect after a link loss starts clean
  connect_timeout_s: 5.0      # ground side: give up reaching the vehicle after this long (TLS + Zenoh open on
                              # loopback take ~20 ms, measured; 5 s covers a slow radio link's first packets)
vehicle:
  # certificate subject common names -> role (the Zenoh access control's subjects). `borea certs` issues
  # borea-<role>[-<label>]; add the labelled ones here.
  common_names:
    ground: [borea-ground]
    observer: [borea-observer]
  watchdog_period_s: 0.05     # link watchdog tick: adds at most 50 ms to the loss detection
  failsafe:
    action: land              # hold | land | return: what the vehicle does after holding on a link loss
    hold_s: 3.0               # hold where the loss found it this long first (a link that comes back within it
                              # resumes with no further action); 0 = the action at once
    return_radius_m: 1.0      # return: within this horizontal distance of home (O) the vehicle lands
    return_min_altitude_m: 3.0  # return: fly home at least this high (clear of the ground near O)
certs:
  valid_days: 365             # endpoint certificates: one year, then `borea certs --rotate ROLE`
  ca_valid_days: 3650         # the link's CA: ten years (it only signs; its key never leaves the bench PC)
ground:
  certs_dir: certs            # ca.pem + <identity>.pem + <identity>.key; `--certs DIR` or $BOREA_CERTS overrides
  identity: ground            # the certificate of this station: ground | observer | ground-<label> ...
