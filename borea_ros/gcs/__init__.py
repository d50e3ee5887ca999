"""The authenticated ground-station link: Zenoh with mutual TLS between the vehicle's graph and the ground.

- ``certs``: the link's CA and the vehicle / ground-station / observer certificates (``borea certs``);
- ``config``: config/gcs.yaml;
- ``zenoh_link``: the sessions of both sides and Zenoh's own verdicts on refused peers;
- ``failsafe``: what the vehicle flies when the ground link is lost;
- ``ground``: the ground side the CLI uses (``borea setpoint/arm/disarm/topics/echo --via``, ``borea gcs``).

The vehicle side is the ``gcs_bridge`` node (``borea_ros.nodes.gcs_bridge``); what crosses the link is the
one table ``borea_msgs_schema.gcs_link``.
"""
