"""The functions behind ``borea topics`` and ``borea echo TOPIC`` (``ros2 topic list/echo`` look-alikes).

``borea topics`` reads DDS built-in discovery (``DCPSPublication`` / ``DCPSSubscription``): every
writer and reader of the domain, from any DDS or ROS 2 process, with its topic and type name. ROS
topics are the DDS topics with the ``rt`` prefix; they are shown with their ROS names and types
(``rt/borea/imu`` · ``sensor_msgs::msg::dds_::Imu_`` → ``/borea/imu [sensor_msgs/msg/Imu]``).

``borea echo`` subscribes with the topic's own QoS (from ``borea_msgs_schema.topics``) and prints each
message as a YAML document separated by ``---``, like ``ros2 topic echo``.

Both return a process exit code: 0 success, 1 nothing received in time, 2 bad input (one line on
stderr).
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import IO, Any

import yaml
from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState
from cyclonedds.domain import DomainParticipant

from borea_msgs_schema.introspect import to_plain
from borea_msgs_schema.topics import topic
from borea_ros.middleware.base import make_backend, resolve_domain_id
from borea_ros.middleware.dds import ensure_cyclonedds_uri, ros_name_from_dds, ros_type_from_dds

__all__ = ["DISCOVERY_WAIT_S", "discover_topics", "echo", "format_message", "list_topics"]

_log = logging.getLogger(__name__)

#: Longest ``borea topics`` listens to discovery (s): SPDP is re-sent every 1 s (cyclonedds.xml), so
#: 2.5 s covers a missed first announcement and the endpoint (SEDP) exchange that follows.
DISCOVERY_WAIT_S = 2.5
#: Stop listening early once the set of endpoints has not changed for this long (s).
DISCOVERY_SETTLE_S = 1.2
#: Discovery polling period (s): sleeps, not a busy wait.
_POLL_S = 0.05
_ALIVE = SampleState.Any | ViewState.Any | InstanceState.Alive


def discover_topics(domain_id: int | None = None, wait_s: float = DISCOVERY_WAIT_S,
                    settle_s: float = DISCOVERY_SETTLE_S,
                    include_hidden: bool = False) -> dict[str, set[str]]:
    """Topics with at least one live writer or reader on the domain: ``{name: {type, ...}}``.

    ROS topics are given by ROS name and type; DDS-only topics (``ros_discovery_info`` …) only with
    ``include_hidden`` and under their DDS names.

    Raises
    ------
    ValueError
        Bad domain id.
    """
    domain = resolve_domain_id(domain_id)
    ensure_cyclonedds_uri()
    participant = DomainParticipant(domain)
    try:
        readers = [BuiltinDataReader(participant, BuiltinTopicDcpsPublication),
                   BuiltinDataReader(participant, BuiltinTopicDcpsSubscription)]
        conditions = [ReadCondition(r, _ALIVE) for r in readers]
        own = participant.guid
        found: dict[str, set[str]] = {}
        start = last_change = time.monotonic()
        while True:
            current: dict[str, set[str]] = {}
            for reader, cond in zip(readers, conditions, strict=True):
                for ep in reader.read(N=100_000, condition=cond):
                    if ep.participant_key == own:
                        continue
                    name = ros_name_from_dds(ep.topic_name)
                    if name is None:
                        if not include_hidden:
                            continue
                        current.setdefault(ep.topic_name, set()).add(ep.type_name)
                    else:
                        current.setdefault(name, set()).add(ros_type_from_dds(ep.type_name))
            now = time.monotonic()
            if current != found:
                found, last_change = current, now
            if now - start >= wait_s or (found and now - last_change >= settle_s):
                return found
            time.sleep(_POLL_S)
    finally:
        participant.__del__()  # the binding's delete (dds_delete of the participant and its readers)


def list_topics(domain_id: int | None = None, *, show_types: bool = True, include_hidden: bool = False,
                wait_s: float = DISCOVERY_WAIT_S, out: IO[str] | None = None) -> int:
    """Print the live topics, one per line, sorted (``name [type]``); exit code 0, or 2 on bad input."""
    out = out or sys.stdout
    try:
        found = discover_topics(domain_id, wait_s=wait_s, include_hidden=include_hidden)
    except ValueError as exc:
        print(f"borea topics: {exc}", file=sys.stderr)
        return 2
    for name in sorted(found):
        types = ", ".join(sorted(found[name]))
        out.write(f"{name} [{types}]\n" if show_types else f"{name}\n")
    out.flush()
    return 0


def format_message(msg: Any) -> str:
    """One message as a YAML document (nested fields indented, arrays as lists), ``ros2 topic echo`` style."""
    text = yaml.safe_dump(to_plain(msg), sort_keys=False, default_flow_style=False, allow_unicode=True)
    return text + "---\n"


@contextmanager
def _stop_on_signals(backend: Any) -> Iterator[None]:
    """SIGINT/SIGTERM end the spin cleanly (handlers restored afterwards; main thread only)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in previous:
        signal.signal(s, lambda *_: backend.shutdown())
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def echo(name: str, count: int | None = None, domain_id: int | None = None, *,
         timeout_s: float | None = None, out: IO[str] | None = None, namespace: str | None = None,
         via: dict | None = None) -> int:
    """Print messages of topic ``name`` until ``count`` were printed, Ctrl-C, or ``timeout_s``; ``via``
    (``open_ground_link`` arguments): over the authenticated ground link (borea_ros/gcs/ground.py).

    Returns
    -------
    int
        0 (count reached or interrupted), 1 (timeout before ``count`` messages), 2 (unknown topic,
        bad count or domain: one line on stderr).
    """
    out = out or sys.stdout
    if count is not None and (isinstance(count, bool) or not isinstance(count, int) or count < 1):
        print(f"borea echo: --count must be a positive integer, got {count!r}", file=sys.stderr)
        return 2
    try:
        spec = topic(name)
        if via is not None:
            from borea_ros.gcs.ground import open_ground_link

            backend = open_ground_link(**via)
        else:
            backend = make_backend(f"borea_echo_{os.getpid()}", domain_id, namespace=namespace)
    except ValueError as exc:
        print(f"borea echo: {exc}", file=sys.stderr)
        return 2
    printed = 0

    def on_message(msg: Any) -> None:
        nonlocal printed
        out.write(format_message(msg))
        out.flush()
        printed += 1

    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    try:
        try:
            backend.create_subscription(spec, on_message)
        except ValueError as exc:  # over the ground link: a topic that is not downlinked
            print(f"borea echo: {exc}", file=sys.stderr)
            return 2
        with _stop_on_signals(backend):
            backend.spin(until=lambda: (count is not None and printed >= count)
                         or (deadline is not None and time.monotonic() >= deadline))
    finally:
        backend.shutdown()
    if count is not None and printed < count and deadline is not None and time.monotonic() >= deadline:
        print(f"borea echo: {printed} of {count} messages on {name} within {timeout_s} s", file=sys.stderr)
        return 1
    return 0
