"""ament_python shim: the ``borea_ros`` ROS 2 package for ``colcon build`` (``ros2 run borea_ros <node>``).

Why here and not at the repository root: colcon's crawler stops descending at the first folder it
identifies as a package, so a root package would hide ``borea_msgs_schema/borea_msgs`` (the ament_cmake
interface package) from it. This folder holds package.xml, the ament resource marker, this shim and
symlinks to the repository's Python packages and ``config/``; the metadata (version, dependencies, entry
points) is read from the root ``pyproject.toml``, the one source that ``pip install .`` also uses.

Installed: the Python packages (with their package data), the node executables into ``lib/borea_ros``
(setup.cfg), and into ``share/borea_ros``: package.xml, the launch file and every config file (under
``share/borea_ros/config``, where ``borea_sim.config.config_dir`` finds them).
"""

import tomllib
from pathlib import Path

from setuptools import find_packages, setup

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
META = PROJECT["project"]
SETUPTOOLS = PROJECT["tool"]["setuptools"]
NAME = "borea_ros"


def _data_files() -> list[tuple[str, list[str]]]:
    launch = sorted(str(p.relative_to(HERE)) for p in (HERE / NAME / "launch").glob("*.py"))
    out = [("share/ament_index/resource_index/packages", [f"resource/{NAME}"]),
           (f"share/{NAME}", ["package.xml"]),
           (f"share/{NAME}/launch", launch)]
    config = HERE / "config"
    folders = sorted({p.parent for p in config.rglob("*.yaml")})
    for folder in folders:
        rel = folder.relative_to(config)
        dest = f"share/{NAME}/config" + ("" if str(rel) == "." else f"/{rel}")
        out.append((dest, sorted(str(p.relative_to(HERE)) for p in folder.glob("*.yaml"))))
    return out


setup(
    name=NAME,
    version=META["version"],
    description=META["description"],
    license=META["license"]["text"],
    packages=find_packages(include=SETUPTOOLS["packages"]["find"]["include"]),
    package_data=SETUPTOOLS["package-data"],
    data_files=_data_files(),
    zip_safe=False,
    entry_points={"console_scripts": [f"{k} = {v}" for k, v in META["scripts"].items()]},
)
