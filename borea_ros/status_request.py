"""One request from a command-line tool to the graph, answered in ``/borea/status``.

``borea setpoint`` and ``borea arm``/``disarm`` both publish a request and read the answer from the
nodes' status values; the backend's lifetime, the status subscription and the deadline are the same for
both and live here, the request and how it is answered stay with each command.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

__all__ = ["status_request"]


def status_request(node_name: str, domain_id: int | None, namespace: str | None, request_topic: str,
                   on_status: Callable[[Any], None], timeout_s: float,
                   exchange: Callable[[Any, Any, float], str | None],
                   via: dict | None = None) -> str | None:
    """Start a backend ``node_name``, subscribe ``on_status`` to ``/borea/status``, create the publisher of
    ``request_topic`` and run ``exchange(backend, publisher, deadline)`` (deadline on the monotonic
    clock, ``timeout_s`` from now); the backend is shut down whatever happens. ``via`` (the
    ``open_ground_link`` arguments: ``via``, ``certs``, ``identity``): over the authenticated ground link
    (``borea_ros.gcs.ground``) instead of the DDS graph.

    Returns what ``exchange`` returns (by convention an error message, or ``None``).
    """
    from borea_msgs_schema.topics import topic
    from borea_ros.middleware.base import make_backend

    if via is not None:
        from borea_ros.gcs.ground import open_ground_link

        backend = open_ground_link(**via)
    else:
        backend = make_backend(node_name, domain_id, namespace=namespace)
    try:
        backend.create_subscription(topic("/borea/status"), on_status)
        pub = backend.create_publisher(topic(request_topic))
        return exchange(backend, pub, time.monotonic() + timeout_s)
    finally:
        backend.shutdown()
