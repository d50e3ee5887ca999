"""DDS mirrors of the ROS 2 Jazzy messages Borea uses, one module per ROS package.

Every class is a cyclonedds ``IdlStruct`` whose ``typename`` is the ROS-mangled DDS type name
(``pkg::msg::dds_::Name_``) and whose fields follow the Jazzy ``.msg`` definition in order and type.
:data:`IDL_TYPES` maps the ROS type name (``"sensor_msgs/msg/Imu"``) to the class.
"""

from __future__ import annotations

from types import ModuleType

from cyclonedds.idl import IdlStruct

from borea_msgs_schema.idl import (
    borea_msgs,
    builtin_interfaces,
    diagnostic_msgs,
    geometry_msgs,
    nav_msgs,
    rcl_interfaces,
    rmw_dds_common,
    rosgraph_msgs,
    sensor_msgs,
    std_msgs,
    tf2_msgs,
)
from borea_msgs_schema.naming import ros_type_name

__all__ = ["IDL_TYPES", "MODULES", "idl_type_for", "ros_type_of"]

MODULES: tuple[ModuleType, ...] = (
    builtin_interfaces, std_msgs, geometry_msgs, sensor_msgs, nav_msgs, rosgraph_msgs, diagnostic_msgs,
    rmw_dds_common, borea_msgs, tf2_msgs, rcl_interfaces,
)


def _collect(modules: tuple[ModuleType, ...]) -> dict[str, type]:
    found: dict[str, type] = {}
    for module in modules:
        for name in module.__all__:
            cls = getattr(module, name)
            if isinstance(cls, type) and issubclass(cls, IdlStruct):
                found[ros_type_name(cls.__idl_typename__)] = cls
    return found


IDL_TYPES: dict[str, type] = _collect(MODULES)


def ros_type_of(idl_type: type) -> str:
    """The ROS type name (``"sensor_msgs/msg/Imu"``) of a mirror class (or instance).

    Raises
    ------
    ValueError
        If the argument is not one of the mirrors.
    """
    cls = idl_type if isinstance(idl_type, type) else type(idl_type)
    name = getattr(cls, "__idl_typename__", None)
    if name is None or not issubclass(cls, IdlStruct):
        raise ValueError(f"{cls.__name__} is not a DDS message mirror (IdlStruct)")
    return ros_type_name(name)


def idl_type_for(ros_type: str) -> type:
    """The mirror class of a ROS type: ``idl_type_for("sensor_msgs/msg/Imu")`` → ``Imu``.

    Raises
    ------
    ValueError
        If the type is malformed or not mirrored here.
    """
    try:
        return IDL_TYPES[ros_type]
    except (KeyError, TypeError):
        raise ValueError(
            f"no DDS mirror for ROS type {ros_type!r} "
            f"(expected 'pkg/msg/Name', one of {len(IDL_TYPES)} known)"
        ) from None
