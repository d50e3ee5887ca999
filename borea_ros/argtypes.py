"""argparse ``type=`` validators shared by every ``borea`` command (one-line errors, exit 2)."""

from __future__ import annotations

import argparse
import math

__all__ = [
    "domain_id",
    "finite_float",
    "namespace",
    "non_negative_float",
    "non_negative_int",
    "positive_float",
    "positive_int",
    "probability",
]


def finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return v


def positive_float(text: str) -> float:
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def non_negative_float(text: str) -> float:
    v = finite_float(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def probability(text: str) -> float:
    v = finite_float(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a probability in [0, 1], got {text!r}")
    return v


def _int_at_least(text: str, low: int) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if v < low:
        raise argparse.ArgumentTypeError(f"must be >= {low}, got {text!r}")
    return v


def non_negative_int(text: str) -> int:
    return _int_at_least(text, 0)


def positive_int(text: str) -> int:
    return _int_at_least(text, 1)


def domain_id(text: str) -> int:
    # imported here: the middleware's base module is ~10 ms of `borea sim`'s start-up (issue 9 section 8)
    from borea_ros.middleware.base import MAX_DOMAIN_ID

    v = non_negative_int(text)
    if v > MAX_DOMAIN_ID:
        raise argparse.ArgumentTypeError(f"ROS domain id must be 0..{MAX_DOMAIN_ID}, got {text!r}")
    return v


def namespace(text: str) -> str:
    """A ROS namespace (``uav1`` or ``/uav1``), normalised (``names.normalize_namespace``)."""
    from borea_ros.middleware.names import normalize_namespace

    try:
        return normalize_namespace(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
