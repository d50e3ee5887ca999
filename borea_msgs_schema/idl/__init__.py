"""DDS mirrors of the ROS 2 Jazzy messages Borea uses and of ``borea_msgs``, one module per ROS package.

Every class is a cyclonedds ``IdlStruct`` dataclass whose ``typename`` is the ROS-mangled DDS type name
(``pkg::msg::dds_::Name_``) and whose fields follow the ``.msg`` definition in order and type. None is
written by hand: :mod:`borea_msgs_schema.mirrorgen` writes ``definitions.json`` from the ``borea_msgs``
``.msg`` files and rosbags' Jazzy type store, and ``_build.py`` makes the classes from it at import.
The package modules (``borea_msgs_schema.idl.sensor_msgs``, ...) are created here, so
``from borea_msgs_schema.idl.sensor_msgs import Imu`` works as for any module.
:data:`IDL_TYPES` maps the ROS type name (``"sensor_msgs/msg/Imu"``) to the class.
"""

from __future__ import annotations

import sys
from types import ModuleType

from cyclonedds.idl import IdlStruct

from borea_msgs_schema.idl import _build
from borea_msgs_schema.naming import ros_type_name

__all__ = ["IDL_TYPES", "MODULES", "idl_type_for", "ros_type_of"]

IDL_TYPES: dict[str, type] = dict(sorted(_build.all_types().items()))


def _package_module(package: str) -> ModuleType:
    module = ModuleType(f"{__name__}.{package}", f"DDS mirrors of ``{package}`` (see borea_msgs_schema.idl).")
    classes = _build.package(package)
    module.__dict__.update(classes)
    module.__all__ = sorted(classes)
    sys.modules[module.__name__] = module
    return module


#: one module per ROS package (``borea_msgs_schema.idl.<package>``), also attributes of this package
MODULES: tuple[ModuleType, ...] = tuple(
    _package_module(p) for p in sorted({name.split("/", 1)[0] for name in IDL_TYPES}))
globals().update({m.__name__.rsplit(".", 1)[1]: m for m in MODULES})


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
