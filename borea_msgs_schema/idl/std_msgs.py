"""DDS mirrors of ``std_msgs`` (ROS 2 Jazzy): Header, String."""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct

from borea_msgs_schema.idl.builtin_interfaces import Time

__all__ = ["Header", "String"]


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    """``std_msgs/msg/Header``: ``builtin_interfaces/Time stamp``, ``string frame_id``.

    In Borea the stamp is the time of validity of the data (simulation time in lockstep).
    """

    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    """``std_msgs/msg/String``: ``string data`` (``/robot_description``: the URDF)."""

    data: str = ""
