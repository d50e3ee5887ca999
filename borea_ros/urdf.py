"""The vehicle's URDF (``robot_description``), generated from config/vehicle.yaml.

``base_link`` carries the mass and principal inertia of Table 1 (rotors excluded, eq. 7) and a visual of
the hub and the two arm bars (frame diameter d); ``rotor_1..4`` hold the propeller discs (diameter of
``propeller.diameter_m``) at the hubs of the "+" layout of eq. (9); the sensor frames (imu_link,
gps_link, mag_link, range_link) are massless links. Every joint is fixed and equals the
``/tf_static`` transform of :func:`borea_ros.tf.fixed_frames`, so RViz's RobotModel and Foxglove's URDF
layer draw the vehicle from ``/robot_description`` + ``/tf``. Shapes are primitives (no meshes: nothing
to install). ``borea urdf [--config DIR] [-o FILE]`` writes it; the navigation node publishes it,
latched, on ``/robot_description``.
"""

from __future__ import annotations

import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

from borea_ros.tf import fixed_frames

__all__ = ["load_vehicle_spec", "urdf_from_config", "vehicle_urdf"]

#: Visual sizes only (no physics uses them): hub box and arm cross-section, m.
_HUB_M = (0.10, 0.10, 0.05)
_ARM_SECTION_M = 0.015
_PROP_THICKNESS_M = 0.005
_PROP_HEIGHT_M = 0.03  # disc above the hub plane


def _rpy(quat_wxyz: tuple[float, float, float, float]) -> tuple[float, float, float]:
    w, x, y, z = quat_wxyz
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _f(*v: float) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def vehicle_urdf(mass_kg: float, inertia_kg_m2: tuple[float, float, float], frame_diameter_m: float,
                 propeller_diameter_m: float, name: str = "borea") -> str:
    """The URDF text (see the module docstring)."""
    ixx, iyy, izz = inertia_kg_m2
    d = frame_diameter_m
    out = [f'<?xml version="1.0"?>\n<robot name={quoteattr(name)}>',
           '  <material name="frame"><color rgba="0.2 0.2 0.2 1"/></material>',
           '  <material name="prop"><color rgba="0.1 0.5 0.9 0.6"/></material>',
           '  <link name="base_link">',
           f'    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{mass_kg:.6g}"/>'
           f'<inertia ixx="{ixx:.6g}" ixy="0" ixz="0" iyy="{iyy:.6g}" iyz="0" izz="{izz:.6g}"/></inertial>',
           f'    <visual><geometry><box size="{_f(*_HUB_M)}"/></geometry><material name="frame"/></visual>',
           f'    <visual><geometry><box size="{_f(d, _ARM_SECTION_M, _ARM_SECTION_M)}"/></geometry>'
           '<material name="frame"/></visual>',
           f'    <visual><geometry><box size="{_f(_ARM_SECTION_M, d, _ARM_SECTION_M)}"/></geometry>'
           '<material name="frame"/></visual>',
           f'    <collision><geometry><box size="{_f(d, d, _HUB_M[2])}"/></geometry></collision>',
           '  </link>']
    for fr in fixed_frames(frame_diameter_m):
        link = [f'  <link name="{fr.name}">']
        if fr.name.startswith("rotor_"):
            link.append(f'    <visual><origin xyz="0 0 {_PROP_HEIGHT_M:g}" rpy="0 0 0"/><geometry>'
                        f'<cylinder radius="{propeller_diameter_m / 2:.6g}" length="{_PROP_THICKNESS_M:g}"/>'
                        '</geometry><material name="prop"/></visual>')
        link.append("  </link>")
        out += link
        out += [f'  <joint name="{fr.name}_joint" type="fixed">',
                '    <parent link="base_link"/>', f'    <child link="{fr.name}"/>',
                f'    <origin xyz="{_f(*fr.xyz)}" rpy="{_f(*_rpy(fr.quat_wxyz))}"/>', "  </joint>"]
    out.append("</robot>\n")
    return "\n".join(out)


def load_vehicle_spec(config_dir: str | Path | None = None):
    """config/vehicle.yaml as ``borea_sim.plant.vehicle.VehicleSpec`` (strict). Raises ConfigError."""
    from borea_sim.config import config_dir as default_dir
    from borea_sim.config import load_dataclass, load_yaml
    from borea_sim.plant.vehicle import VehicleSpec

    path = Path(config_dir or default_dir()) / "vehicle.yaml"
    return load_dataclass(VehicleSpec, load_yaml(path), str(path))


def urdf_from_config(config_dir: str | Path | None = None) -> str:
    """:func:`vehicle_urdf` of config/vehicle.yaml. Raises ConfigError."""
    v = load_vehicle_spec(config_dir)
    return vehicle_urdf(v.mass_kg, tuple(v.inertia_kg_m2), v.frame_diameter_m, v.propeller.diameter_m)
