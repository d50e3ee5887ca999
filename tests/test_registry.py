"""The node registry (borea_msgs_schema.graph) is the one list of nodes: everything else agrees with it."""

from __future__ import annotations

import dataclasses
import importlib
import tomllib
from pathlib import Path

import pytest
from conftest import FakeBackend

from borea_msgs_schema.graph import BOARD_NODES, LOCKSTEP_CHAIN, NODES, graph_nodes, node_spec
from borea_msgs_schema.topics import PUBLISHERS, TOPICS
from borea_ros.params import COMMON_PARAMS_FILE, load_node_params, params_files
from borea_ros.runner import lockstep_cpu_layout, node_command
from borea_sim.config import config_dir

REPO = Path(__file__).resolve().parents[1]
# optional nodes (gcs_bridge) need a live link to start: tests/test_gcs_link.py runs them
SIM_NODES = [n for n in NODES if "sim" in n.graphs and not n.optional]


def test_entry_points_are_the_registry():
    scripts = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["scripts"]
    want = {n.name: n.entry_point for n in NODES}
    missing = {k: v for k, v in want.items() if scripts.get(k) != v}
    assert not missing, f"pyproject.toml [project.scripts] lacks or differs: {missing}"
    extra = set(scripts) - set(want) - {"borea"}
    assert not extra, f"entry points of no registry node: {extra}"


def test_installed_params_files_are_the_registry():
    """Every file of config/ros/ is installed (pip: pyproject data-files; colcon: ros/borea_ros/setup.py
    installs all of config/, tests/test_packaging.py checks both trees), and they are the registry's."""
    data = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["data-files"]
    assert data["share/borea_ros/config/ros"] == ["config/ros/*.yaml"]
    installed = {f"config/ros/{p.name}" for p in (REPO / "config" / "ros").glob("*.yaml")}
    want = {f"config/{COMMON_PARAMS_FILE}"} | {f"config/{n.params_file}" for n in NODES}
    assert installed == want
    for f in want:
        assert (REPO / f).is_file(), f


@pytest.mark.parametrize("spec", NODES, ids=lambda n: n.name)
def test_every_node_has_a_main_and_loadable_params(spec):
    module = importlib.import_module(spec.module)
    assert callable(module.main)
    node_cls = next(v for v in vars(module).values() if isinstance(v, type) and v.__module__ == spec.module
                    and hasattr(v, "params_type"))
    params = load_node_params(spec.name, params_type=node_cls.params_type)
    assert dataclasses.is_dataclass(params)
    assert [p.name for p in params_files(spec.name)] == ["common.yaml", f"{spec.name}.yaml"]
    cmd = node_command(spec.name, 3, [])
    assert cmd[cmd.index("-m") + 1] == spec.module and cmd.count("--params") == 2


def _drive(spec, **overrides):
    module = importlib.import_module(spec.module)
    node_cls = next(v for v in vars(module).values() if isinstance(v, type) and v.__module__ == spec.module
                    and hasattr(v, "params_type"))
    params = dataclasses.replace(load_node_params(spec.name, params_type=node_cls.params_type), **overrides)
    be = FakeBackend()
    node = node_cls(spec.name, be, params)
    node.close()
    return be


@pytest.mark.parametrize("spec", SIM_NODES, ids=lambda n: n.name)
def test_nodes_use_exactly_the_registry_topics(spec):
    """Over its modes a node subscribes to exactly its registry row and publishes only topics whose
    publisher names it (the topic table)."""
    subs: set[str] = set()
    published: set[str] = set()
    for realtime, recorder in ((False, True), (True, False)):
        be = _drive(spec, realtime=realtime, recorder=recorder)
        subs |= be.subscribed
        published |= set(be.out)
    assert subs == set(spec.subscribes)
    allowed = {t.name for t in spec.publishes} | {t.name for t in TOPICS.values() if "all" in t.publishers}
    assert published <= allowed, published - allowed
    assert {t.name for t in spec.publishes} <= published


def test_topic_table_publishers_are_registry_nodes():
    names = {n.name for n in NODES}
    assert set(PUBLISHERS) == names | {"recorder", "user", "all"}
    for t in TOPICS.values():
        assert set(t.publishers) <= set(PUBLISHERS)


def test_graph_order_and_derived_roles():
    sim = [n.name for n in graph_nodes("sim")]
    assert sim == ["sensors", "navigation", "guidance", "control", "plant_sim"]
    with_link = [n.name for n in graph_nodes("sim", include=("gcs_bridge",))]
    assert with_link == ["sensors", "navigation", "guidance", "control", "gcs_bridge", "plant_sim"]
    assert next(n.name for n in graph_nodes("hw")) == "mavlink_bridge"
    assert LOCKSTEP_CHAIN == ("plant_sim", "sensors", "navigation", "control")
    assert set(BOARD_NODES) == {"mavlink_bridge", "plant_sim", "px4_bridge"}
    assert "px4_bridge" not in [n.name for n in graph_nodes("hw")]        # optional: only when asked for
    layout = lockstep_cpu_layout([0, 1])
    assert set(layout) == set(LOCKSTEP_CHAIN) | {"guidance"}
    assert layout["guidance"] == layout["navigation"]
    assert lockstep_cpu_layout(range(5))["guidance"] == 4  # the CPU left over


def test_unknown_node_and_graph_are_one_line_errors():
    with pytest.raises(ValueError, match=r"unknown node 'plant' \(known: .*plant_sim"):
        node_spec("plant")
    with pytest.raises(ValueError, match="unknown graph"):
        graph_nodes("hil")
    assert (config_dir() / COMMON_PARAMS_FILE).is_file()
