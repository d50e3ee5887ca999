"""The ``borea_msgs`` interface package on disk and a rosbags typestore that knows it.

rosbags' Jazzy typestore holds the real ROS 2 Jazzy definitions; registering the ``.msg`` files of
``borea_msgs`` into it gives an independent CDR implementation for every type of the graph (used by the
byte-compatibility tests and by anyone writing rosbag2 files with the custom types).
"""

from __future__ import annotations

from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

__all__ = ["PACKAGE_NAME", "PX4_PACKAGE_NAME", "borea_type_definitions", "jazzy_typestore", "msg_files",
           "package_dir", "px4_msg_files", "px4_type_definitions", "rihs01"]

PACKAGE_NAME = "borea_msgs"
#: PX4's uXRCE-DDS message package: the few types the px4_bridge needs, written here from PX4's
#: documented fields (``px4_msgs/msg/*.msg``, names and field order as PX4's: the wire layout)
PX4_PACKAGE_NAME = "px4_msgs"


def package_dir() -> Path:
    """The ament package folder ``borea_msgs_schema/borea_msgs`` (package.xml, CMakeLists.txt, msg/)."""
    return Path(__file__).resolve().parent / PACKAGE_NAME


def msg_files() -> dict[str, Path]:
    """``{"borea_msgs/msg/RotorCommand": path, ...}`` for every ``msg/*.msg`` of the package."""
    folder = package_dir() / "msg"
    return {f"{PACKAGE_NAME}/msg/{p.stem}": p for p in sorted(folder.glob("*.msg"))}


def px4_msg_files() -> dict[str, Path]:
    """``{"px4_msgs/msg/ActuatorMotors": path, ...}``: the PX4 types of ``borea_msgs_schema/px4_msgs``."""
    folder = Path(__file__).resolve().parent / PX4_PACKAGE_NAME / "msg"
    return {f"{PX4_PACKAGE_NAME}/msg/{p.stem}": p for p in sorted(folder.glob("*.msg"))}


def _parse(files: dict[str, Path]) -> dict:
    types: dict = {}
    for name, path in files.items():
        try:
            types.update(get_types_from_msg(path.read_text(encoding="utf-8"), name))
        except Exception as exc:  # rosbags raises its own TypesysError with a parser trace
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ValueError(f"{path.name}: does not parse as a ROS 2 .msg: {first}") from None
    return types


def px4_type_definitions() -> dict:
    """The parsed PX4 ``.msg`` files (rosbags' form), as :func:`borea_type_definitions`."""
    return _parse(px4_msg_files())


def borea_type_definitions() -> dict:
    """The parsed ``.msg`` files, in rosbags' ``{name: (constants, fields)}`` form.

    Raises
    ------
    ValueError
        If a ``.msg`` file does not parse (rosbags' message is included).
    """
    return _parse(msg_files())


def jazzy_typestore() -> Typestore:
    """A fresh rosbags typestore: the ROS 2 Jazzy definitions plus ``borea_msgs`` and the PX4 types."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(borea_type_definitions())
    store.register(px4_type_definitions())
    return store


def rihs01(ros_type: str, store: Typestore | None = None) -> str:
    """The REP-2011 type hash (``RIHS01_<sha256>``) that Jazzy RMWs advertise for ``ros_type``.

    Raises
    ------
    ValueError
        If the type is unknown to the typestore.
    """
    store = store or jazzy_typestore()
    if ros_type not in store.fielddefs:
        raise ValueError(f"type {ros_type!r} is neither a Jazzy type nor a borea_msgs type")
    return store.hash_rihs01(ros_type)
