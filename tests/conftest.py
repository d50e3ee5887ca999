"""Shared test fixtures: the shipped configuration loaded once, and test fakes (a middleware backend
that records what a node creates and lets a test drive it)."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import pytest


@pytest.fixture(scope="session")
def cfg():
    """The shipped :class:`~borea_sim.sim_config.SimConfig` (config/*.yaml; frozen, shared by all tests)."""
    from borea_sim.sim_config import load_sim_config

    return load_sim_config()


@pytest.fixture(scope="session")
def env_real():
    """The shipped environment (config/environment.yaml: gravity, air, wind as configured)."""
    from borea_sim.plant.wind import load_environment

    return load_environment()


class FakeEndpoint:
    """Publisher / subscription / timer stand-in: always matched, keeps what is published."""

    matched_count = 1

    def __init__(self, log: list | None = None) -> None:
        self.log = log

    def publish(self, msg: Any) -> None:
        if self.log is not None:
            self.log.append(msg)

    def publish_cdr(self, data: bytes) -> None:
        if self.log is not None:
            self.log.append(data)

    def flush(self) -> None:
        pass

    def cancel(self) -> None:
        pass

    def close(self) -> None:
        pass


class FakeBackend:
    """Just enough of a :class:`borea_ros.middleware.base.Backend` to build a node and drive it by hand.

    ``out[topic]`` holds what the node published there; ``subscribed`` the topics it subscribed to;
    :meth:`deliver` hands CDR bytes to a raw subscription, :meth:`deliver_msg` a message to a typed one.
    """

    logger = logging.getLogger("fake_backend")
    is_shutdown = True  # a node's own threads see a stopped backend and return at once
    namespace = "/"

    def __init__(self, now_ns: int = 0) -> None:
        self.raw: dict[str, Callable[[bytes, int], None]] = {}
        self.typed: dict[str, Callable[[Any], None]] = {}
        self.out: dict[str, list] = {}
        self.subscribed: set[str] = set()
        self._now_ns = now_ns

    def create_publisher(self, spec, batch: bool = False) -> FakeEndpoint:
        return FakeEndpoint(self.out.setdefault(spec.name, []))

    def create_subscription(self, spec, callback) -> FakeEndpoint:
        self.subscribed.add(spec.name)
        self.typed[spec.name] = callback
        return FakeEndpoint()

    def create_raw_subscription(self, spec, callback) -> FakeEndpoint:
        self.subscribed.add(spec.name)
        self.raw[spec.name] = callback
        return FakeEndpoint()

    def create_timer(self, period_s, callback) -> FakeEndpoint:
        return FakeEndpoint()

    def now_ns(self) -> int:
        return self._now_ns

    def declare_parameters(self, params, on_set=None) -> None:
        self.parameters = {p.name: p for p in params}
        self.on_set = on_set

    def shutdown(self) -> None:
        pass

    def deliver(self, name: str, data: bytes) -> None:
        self.raw[name](data, 0)

    def deliver_msg(self, name: str, msg: Any) -> None:
        self.typed[name](msg)


@pytest.fixture
def fake_backend() -> FakeBackend:
    return FakeBackend()


@pytest.fixture
def stock_node():
    """A plain rclpy node (own context) in the test process: a ROS user's own node or tool; ``make(domain)``
    gives ``(node, executor)``, torn down after the test (tests/test_ros_user.py, test_ros_launch.py)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    from borea_ros.middleware.rclpy_backend import ensure_fastdds_profile

    ensure_fastdds_profile()
    made = []

    def make(domain: int):
        ctx = Context()
        rclpy.init(args=[], context=ctx, domain_id=domain)
        node = rclpy.create_node("stock_user", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        made.append((ctx, node, ex))
        return node, ex

    yield make
    for ctx, node, ex in made:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
