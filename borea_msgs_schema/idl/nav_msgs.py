"""DDS mirrors of ``nav_msgs`` (ROS 2 Jazzy): Odometry, Path."""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t

from borea_msgs_schema.idl.geometry_msgs import PoseStamped, PoseWithCovariance, TwistWithCovariance
from borea_msgs_schema.idl.std_msgs import Header

__all__ = ["Odometry", "Path"]


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    """``nav_msgs/msg/Odometry``.

    ``pose`` is expressed in ``header.frame_id``, ``twist`` in ``child_frame_id`` (message definition).
    """

    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class Path(IdlStruct, typename="nav_msgs::msg::dds_::Path_"):
    """``nav_msgs/msg/Path``: ``std_msgs/Header header``, ``geometry_msgs/PoseStamped[] poses``."""

    header: Header = field(default_factory=Header)
    poses: t.sequence[PoseStamped] = field(default_factory=list)
