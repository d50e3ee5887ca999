"""The block diagram holds in the imports (docs/architecture.md): checked on grimp's import graph (the engine
of import-linter), lazy and TYPE_CHECKING imports included."""

from __future__ import annotations

import pytest

grimp = pytest.importorskip("grimp")

from borea_tools.architecture import cycles  # noqa: E402

BLOCKS = ["plant", "sensors", "navigation", "guidance", "control", "supervisor"]
#: what sits above the blocks: the batch loop, the factories, the campaign and the log/report
ABOVE = ["simulation", "stack", "campaign"]
#: cycles still waiting for a move (docs/architecture.md); none left
KNOWN_CYCLES: list[set[str]] = []


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("borea_sim", "borea_ros", "borea_tools", "borea_msgs_schema", cache_dir=None)


def _chain(graph, importer: str, imported: str) -> list[str] | None:
    return graph.find_shortest_chain(importer, imported, as_packages=True)


def test_borea_sim_imports_no_middleware_no_node_and_no_tool(graph):
    for other in ("borea_ros", "borea_tools", "borea_msgs_schema"):
        assert _chain(graph, "borea_sim", other) is None, other


def test_the_product_reaches_the_tools_only_through_the_bench_command(graph):
    direct = graph.find_matching_direct_imports(import_expression="borea_ros.** -> borea_tools.**")
    assert {d["importer"] for d in direct} <= {"borea_ros.cli"}


def test_maths_and_the_compiled_machinery_import_no_block(graph):
    """Below the blocks: the maths and the compiled-kernel machinery (its AOT build driver, which flies
    simulations to compile them, sits on top of everything and is left out)."""
    below = graph.find_descendants("borea_sim.maths") | graph.find_descendants("borea_sim._compiled")
    low = [m for m in below if m != "borea_sim._compiled.aot"]
    for module in low:
        for high in [*BLOCKS, *ABOVE, "mission", "design", "gnc_params", "sim_config", "signals"]:
            assert _chain(graph, module, f"borea_sim.{high}") is None, (module, high)


def test_no_block_imports_what_sits_above_it(graph):
    for block in [*BLOCKS, "design", "mission"]:
        for high in ABOVE:
            assert _chain(graph, f"borea_sim.{block}", f"borea_sim.{high}") is None, (block, high)


def test_navigation_the_plant_and_the_flight_log_do_not_import_control(graph):
    for block in ("navigation", "plant", "sensors", "mission"):
        assert _chain(graph, f"borea_sim.{block}", "borea_sim.control") is None, block
    assert _chain(graph, "borea_sim.plant", "borea_sim.sensors") is None


def test_no_import_cycles_between_modules(graph):
    found = [c for c in cycles(graph) if c not in KNOWN_CYCLES]
    assert found == []


def test_the_cycle_finder_finds_a_cycle():
    g = grimp.ImportGraph()
    for m in ("borea_sim", "borea_sim.a", "borea_sim.b", "borea_sim.c"):
        g.add_module(m)
    g.add_import(importer="borea_sim.a", imported="borea_sim.b")
    g.add_import(importer="borea_sim.b", imported="borea_sim.a")
    g.add_import(importer="borea_sim.b", imported="borea_sim.c")
    assert cycles(g) == [{"borea_sim.a", "borea_sim.b"}]
