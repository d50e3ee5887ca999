"""The ground-station link's allow-list — one table: what crosses the authenticated Zenoh link, which way,
for which certificate role.

The vehicle's DDS graph never leaves the vehicle (loopback only); the ``gcs_bridge`` node carries exactly
these routes over Zenoh with mutual TLS (``borea_ros.gcs``). Everything that knows the link derives from
:data:`LINK_ROUTES`: the bridge's DDS endpoints, the vehicle's Zenoh access-control rules
(:func:`access_rules`: per certificate role, ingress and egress), the ground-side CLI and the tests.

- **uplink** (ground → vehicle): only the command topics, and only for the ``ground`` role. Each uplinked
  command is checked on the vehicle exactly as the graph checks it (``check``: the guidance node's
  setpoint validation, the board's arm decoding) before it is published on the graph.
- **downlink** (vehicle → ground): the telemetry an operator watches, for ``ground`` and ``observer``.
  ``max_rate_hz`` caps the 50 Hz streams on the link (None: every message; status, logs and the
  acknowledgements are never thinned).

A route whose ``topic`` has no leading slash is link-only (not a graph topic): the ground station's
heartbeat, which the vehicle's link-loss watchdog reads.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = ["DOWNLINK", "HEARTBEAT", "LINK_ROUTES", "ROLES", "UPLINK", "LinkRoute", "access_rules",
           "link_key", "route_of_key"]

#: Certificate roles (the subject common name ``borea-<role>[-<label>]``, ``borea_ros.gcs.certs``).
ROLES = ("vehicle", "ground", "observer")
_WATCHERS = ("ground", "observer")
#: Link-only route: the ground station's heartbeat (JSON, ``borea_ros.gcs.heartbeat``).
HEARTBEAT = "link/heartbeat"
#: Downlink cap of the 50 Hz streams (Hz): a ground display redraws at 10-30 Hz; at 10 Hz odometry and
#: guidance state take ~8 kB/s of the whole set's ~47 kB/s on the wire (`borea bench --only gcs`,
#: docs/middleware.md section 10). /tf is not capped: two nodes publish it, a rate gate would drop one.
_STREAM_CAP_HZ = 10.0


@dataclass(frozen=True)
class LinkRoute:
    """One route of the link.

    Attributes
    ----------
    topic : str
        ROS name of a graph topic (``/borea/setpoint``) or a link-only name (``link/heartbeat``).
    direction : {"uplink", "downlink"}
    roles : tuple of str
        Certificate roles allowed on it (the access control enforces it in Zenoh).
    check : {"setpoint", "arm", "heartbeat"} or None
        Uplink: the validation applied on the vehicle before anything reaches the graph.
    max_rate_hz : float or None
        Downlink: at most this rate on the link (None: every message).
    """

    topic: str
    direction: Literal["uplink", "downlink"]
    roles: tuple[str, ...]
    check: Literal["setpoint", "arm", "heartbeat"] | None = None
    max_rate_hz: float | None = None

    def __post_init__(self) -> None:
        if self.direction not in ("uplink", "downlink"):
            raise ValueError(f"route {self.topic}: direction must be uplink or downlink")
        if not self.roles or not set(self.roles) <= set(ROLES):
            raise ValueError(f"route {self.topic}: roles must be a non-empty subset of {ROLES}")
        if self.direction == "uplink" and (self.check is None or self.roles != ("ground",)):
            raise ValueError(f"route {self.topic}: an uplink route is checked and for the ground role only")
        if self.topic.startswith("/"):
            from borea_msgs_schema.topics import topic

            topic(self.topic)  # a graph topic must be in the topic table

    @property
    def graph_topic(self) -> bool:
        """A topic of the DDS graph (else link-only)."""
        return self.topic.startswith("/")


LINK_ROUTES: tuple[LinkRoute, ...] = (
    LinkRoute("/borea/setpoint", "uplink", ("ground",), "setpoint"),
    LinkRoute("/borea/cmd/arm", "uplink", ("ground",), "arm"),
    LinkRoute(HEARTBEAT, "uplink", ("ground",), "heartbeat"),
    LinkRoute("/borea/status", "downlink", _WATCHERS),
    LinkRoute("/borea/nav/odometry", "downlink", _WATCHERS, max_rate_hz=_STREAM_CAP_HZ),
    LinkRoute("/borea/guidance/state", "downlink", _WATCHERS, max_rate_hz=_STREAM_CAP_HZ),
    LinkRoute("/tf", "downlink", _WATCHERS),
    LinkRoute("/rosout", "downlink", _WATCHERS),
    LinkRoute("/diagnostics", "downlink", _WATCHERS),
)
UPLINK: tuple[LinkRoute, ...] = tuple(r for r in LINK_ROUTES if r.direction == "uplink")
DOWNLINK: tuple[LinkRoute, ...] = tuple(r for r in LINK_ROUTES if r.direction == "downlink")


def link_key(prefix: str, topic: str) -> str:
    """Zenoh key of a route: ``<prefix>/<topic without its leading slash>`` (``borea/vehicle/tf``)."""
    prefix = prefix.strip("/")
    if not prefix or any(c in prefix for c in "*$?#"):
        raise ValueError(f"link key prefix {prefix!r}: a plain key expression such as 'borea/vehicle'")
    return f"{prefix}/{topic.lstrip('/')}"


def route_of_key(prefix: str, key: str) -> LinkRoute | None:
    """The route whose key is ``key`` (None: not a route of this link)."""
    for r in LINK_ROUTES:
        if link_key(prefix, r.topic) == key:
            return r
    return None


def access_rules(prefix: str, common_names: dict[str, tuple[str, ...]]) -> dict:
    """The vehicle's Zenoh ``access_control`` configuration for this table.

    Default deny. A role may put on the vehicle (ingress) only its uplink keys, and receive (egress) only
    its downlink keys; subscriber declarations are allowed the same way round, so a peer's Zenoh learns
    only the routes it may use. ``common_names``: role → the certificate common names that carry it.
    """
    rules, policies, subjects = [], [], []
    for role in ROLES:
        names = tuple(common_names.get(role, ()))
        if not names:
            continue
        up = [link_key(prefix, r.topic) for r in UPLINK if role in r.roles]
        down = [link_key(prefix, r.topic) for r in DOWNLINK if role in r.roles]
        ids = []
        for kind, flow, messages, keys in (
                ("uplink", "ingress", ["put"], up), ("uplink-declare", "egress", ["declare_subscriber"], up),
                ("downlink", "egress", ["put"], down),
                ("downlink-declare", "ingress", ["declare_subscriber"], down)):
            if keys:
                rid = f"{role}-{kind}"
                rules.append({"id": rid, "permission": "allow", "flows": [flow], "messages": messages,
                              "key_exprs": keys})
                ids.append(rid)
        if ids:
            subjects.append({"id": role, "cert_common_names": list(names)})
            policies.append({"id": f"{role}-policy", "rules": ids, "subjects": [role]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
            "policies": policies}
