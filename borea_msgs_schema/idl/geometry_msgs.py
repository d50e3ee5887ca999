"""DDS mirrors of ``geometry_msgs`` (ROS 2 Jazzy).

Vector3, Point, Quaternion, Pose, PoseWithCovariance, Twist, TwistWithCovariance, PointStamped,
Vector3Stamped, PoseStamped. Covariances are row-major, in the order of the message definition
(x, y, z, rotation about x, y, z).
"""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t

from borea_msgs_schema.idl._defaults import zeros
from borea_msgs_schema.idl.std_msgs import Header

__all__ = ["Point", "PointStamped", "Pose", "PoseStamped", "PoseWithCovariance", "Quaternion", "Transform",
           "TransformStamped", "Twist", "TwistWithCovariance", "Vector3", "Vector3Stamped"]


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    """``geometry_msgs/msg/Vector3``: ``float64 x, y, z`` (a free vector)."""

    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    """``geometry_msgs/msg/Point``: ``float64 x, y, z`` (a position)."""

    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    """``geometry_msgs/msg/Quaternion``: ``float64 x, y, z, w`` — note the scalar part comes LAST.

    Defaults to the identity (``w = 1``) as in the Jazzy definition.
    """

    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0
    w: t.float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    """``geometry_msgs/msg/Pose``: ``Point position``, ``Quaternion orientation``."""

    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    """``geometry_msgs/msg/PoseWithCovariance``: ``Pose pose``, ``float64[36] covariance``."""

    pose: Pose = field(default_factory=Pose)
    covariance: t.array[t.float64, 36] = field(default_factory=zeros(36))


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    """``geometry_msgs/msg/Twist``: ``Vector3 linear``, ``Vector3 angular``."""

    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    """``geometry_msgs/msg/TwistWithCovariance``: ``Twist twist``, ``float64[36] covariance``."""

    twist: Twist = field(default_factory=Twist)
    covariance: t.array[t.float64, 36] = field(default_factory=zeros(36))


@dataclass
class PointStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PointStamped_"):
    """``geometry_msgs/msg/PointStamped``: ``std_msgs/Header header``, ``Point point``."""

    header: Header = field(default_factory=Header)
    point: Point = field(default_factory=Point)


@dataclass
class Vector3Stamped(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3Stamped_"):
    """``geometry_msgs/msg/Vector3Stamped``: ``std_msgs/Header header``, ``Vector3 vector``."""

    header: Header = field(default_factory=Header)
    vector: Vector3 = field(default_factory=Vector3)


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    """``geometry_msgs/msg/PoseStamped``: ``std_msgs/Header header``, ``Pose pose``."""

    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    """``geometry_msgs/msg/Transform`` (ROS 2 Jazzy)."""

    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    """``geometry_msgs/msg/TransformStamped`` (ROS 2 Jazzy): ``header.frame_id`` parent, ``child_frame_id``
    child."""

    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)
