"""DDS mirrors of ``rcl_interfaces`` (ROS 2 Jazzy): Log (``/rosout``)."""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t

from borea_msgs_schema.idl.builtin_interfaces import Time

__all__ = ["Log"]


@dataclass
class Log(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    """``rcl_interfaces/msg/Log``: one log record of a node (what rcl publishes on ``/rosout``)."""

    DEBUG = 10
    INFO = 20
    WARN = 30
    ERROR = 40
    FATAL = 50

    stamp: Time = field(default_factory=Time)
    level: t.uint8 = 0
    name: str = ""
    msg: str = ""
    file: str = ""
    function: str = ""
    line: t.uint32 = 0
