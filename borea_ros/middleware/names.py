"""ROS 2 name resolution for both backends: node namespace (``__ns``) and topic remapping (``-r a:=b``).

The topic table (``borea_msgs_schema.topics``) spells every topic with a leading slash, but the graph's
topics are *relative* in the ROS sense (``borea/imu``, ``clock``, ``tf``): a node in namespace ``/uav1``
uses ``/uav1/borea/imu``, so two vehicles share one DDS domain (``borea run sim --namespace uav1``). Only
the graph-wide monitoring topics of :data:`GLOBAL_TOPICS` stay absolute, as every ROS tool expects
(``/rosout``, ``/diagnostics``).

Resolution follows rcl (``rcl_expand_topic_name`` then ``rcl_remap_topic_name``): the name is expanded
against the namespace, then the first remap rule whose expanded ``from`` equals it gives the expanded
``to``. A rule may be limited to one node (``navigation:/borea/imu:=/x``). The rclpy backend lets rcl do
exactly this (it passes the relative name, the namespace and the rules); the embedded Cyclone backend
uses :func:`resolve_topic`.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

__all__ = ["GLOBAL_TOPICS", "Remap", "expand", "normalize_namespace", "parse_remap", "resolve_topic",
           "table_name"]

#: Topics that stay absolute whatever the namespace: one graph-wide log and diagnostics stream.
GLOBAL_TOPICS = frozenset({"/rosout", "/diagnostics", "/parameter_events"})
_TOKEN = r"[A-Za-z_][A-Za-z0-9_]*"
_NS_RE = re.compile(rf"^(/{_TOKEN})*$")
_NAME_RE = re.compile(rf"^~?/?({_TOKEN})(/{_TOKEN})*$|^~$")


@dataclass(frozen=True)
class Remap:
    """One ``[node:]from:=to`` rule (``node`` None: every node)."""

    source: str
    target: str
    node: str | None = None


def normalize_namespace(ns: str | None) -> str:
    """``None``/``""``/``"/"`` → ``"/"``; ``"uav1"`` → ``"/uav1"``; ``"/a/b/"`` → ``"/a/b"``.

    Raises
    ------
    ValueError
        Not a valid ROS namespace (tokens of letters, digits, ``_``, not starting with a digit).
    """
    text = (ns or "").strip()
    if text in ("", "/"):
        return "/"
    text = "/" + text.strip("/")
    if not _NS_RE.match(text):
        raise ValueError(f"invalid namespace {ns!r}: use '/'-separated tokens of letters, digits, '_'")
    return text


def expand(name: str, namespace: str = "/", node_name: str = "") -> str:
    """The fully qualified name: absolute unchanged, ``a/b`` → ``<ns>/a/b``, ``~/a`` → ``<ns>/<node>/a``.

    Raises
    ------
    ValueError
        Malformed name.
    """
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ValueError(f"invalid topic name {name!r}")
    if name.startswith("/"):
        return name
    base = namespace.rstrip("/")
    if name.startswith("~"):
        base = f"{base}/{node_name}"
        name = name[1:].lstrip("/")
        if not name:
            return base
    return f"{base}/{name}"


def parse_remap(rule: str) -> Remap:
    """``"/borea/imu:=/x"`` or ``"navigation:/borea/imu:=/x"`` → :class:`Remap`.

    Raises
    ------
    ValueError
        Not ``[node:]from:=to``, or a special rule (``__ns``, ``__node``: handled by the caller).
    """
    source, sep, target = rule.partition(":=")
    node = None
    if ":" in source:
        node, source = source.split(":", 1)
    if not sep or not source or not target:
        raise ValueError(f"remap {rule!r}: expected [node:]from:=to")
    if source.startswith("__"):
        raise ValueError(f"remap {rule!r}: {source} is not a topic remap")
    for name in (source, target):
        expand(name)  # validates
    return Remap(source, target, node or None)


def table_name(name: str) -> str:
    """The ROS name a node uses for table topic ``name``: relative (``borea/imu``), except
    :data:`GLOBAL_TOPICS` and DDS-only names (no leading slash), which are returned unchanged."""
    if not name.startswith("/") or name in GLOBAL_TOPICS:
        return name
    return name[1:]


def resolve_topic(name: str, namespace: str = "/", remaps: Sequence[Remap] | Iterable[Remap] = (),
                  node_name: str = "") -> str:
    """The fully qualified name of table topic ``name`` (see :func:`table_name`) in ``namespace`` after
    ``remaps`` (first matching rule wins, as rcl). DDS-only names are returned unchanged."""
    if not name.startswith("/"):
        return name
    full = expand(table_name(name), namespace, node_name)
    for r in remaps:
        if r.node not in (None, node_name):
            continue
        if expand(r.source, namespace, node_name) == full:
            return expand(r.target, namespace, node_name)
    return full
