"""tf frames of the vehicle (REP-105) and the tf2_msgs/TFMessage payloads the nodes publish.

Tree::

    map ──► base_link          navigation estimate (/tf, every control tick)
     └────► base_link_truth    plant truth, simulation only (/tf, every control tick)
    base_link ──► imu_link, gps_link, mag_link, range_link, rotor_1..4   (/tf_static, latched)

``map`` is L (ENU, origin O), ``base_link`` B (FLU, CoM). The sensor models sample every sensor at the
CoM (no lever arm: borea_sim/sensors), so the sensor frames are pure rotations of ``base_link``:
identity, except ``range_link`` whose +x is the ultrasound beam along -b3 (sensor_msgs/Range
convention). The rotor frames sit at the hubs of the "+" layout of eq. (9) (arm d/2, config/vehicle.yaml
``frame_diameter_m``). The same fixed joints are in the URDF (:mod:`borea_ros.urdf`).

:func:`tf_cdr` encodes a one-transform TFMessage without a Python serializer (a template per frame pair,
the stamp and the 7 doubles patched in; byte-identical to ``cdr.serialize``, tests/test_ros_user.py): it
is published every control tick on the lockstep path.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from functools import cache

from borea_msgs_schema.cdr import header, serialize
from borea_msgs_schema.idl.geometry_msgs import Quaternion, Transform, TransformStamped, Vector3
from borea_msgs_schema.idl.tf2_msgs import TFMessage
from borea_msgs_schema.topics import FRAME_BODY, FRAME_LOCAL, FRAME_RANGE

__all__ = ["FRAME_TRUTH", "FixedFrame", "fixed_frames", "static_tf_message", "tf_cdr", "transform_stamped"]

FRAME_TRUTH = "base_link_truth"  # the plant's true body frame (simulation), child of map
_NS = 1_000_000_000
_SQRT_HALF = math.sqrt(0.5)


@dataclass(frozen=True)
class FixedFrame:
    """A fixed child frame of ``base_link``: translation (m, FLU) and rotation (w, x, y, z)."""

    name: str
    xyz: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


def fixed_frames(frame_diameter_m: float) -> tuple[FixedFrame, ...]:
    """The sensor and rotor frames (see the module docstring)."""
    arm = 0.5 * frame_diameter_m
    rotors = ((arm, 0.0), (0.0, arm), (-arm, 0.0), (0.0, -arm))  # eq. (9): front, left, rear, right
    return (
        FixedFrame("imu_link", (0.0, 0.0, 0.0)),
        FixedFrame("gps_link", (0.0, 0.0, 0.0)),
        FixedFrame("mag_link", (0.0, 0.0, 0.0)),
        # +90 deg about y: +x (the beam) onto -z (down, -b3)
        FixedFrame(FRAME_RANGE, (0.0, 0.0, 0.0), (_SQRT_HALF, 0.0, _SQRT_HALF, 0.0)),
        *(FixedFrame(f"rotor_{k + 1}", (x, y, 0.0)) for k, (x, y) in enumerate(rotors)),
    )


def transform_stamped(stamp_ns: int, parent: str, child: str, xyz, quat_wxyz) -> TransformStamped:
    """One TransformStamped (the pose of ``child`` in ``parent``)."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    return TransformStamped(header=header(stamp_ns, parent), child_frame_id=child,
                            transform=Transform(translation=Vector3(*(float(v) for v in xyz)),
                                                rotation=Quaternion(x=x, y=y, z=z, w=w)))


def static_tf_message(frame_diameter_m: float, stamp_ns: int = 0) -> TFMessage:
    """``/tf_static``: every :func:`fixed_frames` frame under ``base_link``."""
    return TFMessage(transforms=[transform_stamped(stamp_ns, FRAME_BODY, f.name, f.xyz, f.quat_wxyz)
                                 for f in fixed_frames(frame_diameter_m)])


@cache
def _template(parent: str, child: str) -> bytes:
    return serialize(TFMessage(transforms=[transform_stamped(0, parent, child, (0, 0, 0), (1, 0, 0, 0))]))


_STAMP = struct.Struct("<iI")
_POSE = struct.Struct("<7d")
#: encapsulation header (4) + sequence length (4), then the Header's Time
_STAMP_AT = 8


def tf_cdr(stamp_ns: int, xyz, quat_wxyz, child: str = FRAME_BODY, parent: str = FRAME_LOCAL) -> bytes:
    """``cdr.serialize`` of a TFMessage holding one transform ``parent → child``, fast."""
    t = bytearray(_template(parent, child))
    _STAMP.pack_into(t, _STAMP_AT, *divmod(int(stamp_ns), _NS))
    w, x, y, z = quat_wxyz
    _POSE.pack_into(t, len(t) - _POSE.size, float(xyz[0]), float(xyz[1]), float(xyz[2]),
                    float(x), float(y), float(z), float(w))
    return bytes(t)
