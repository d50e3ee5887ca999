"""The simulation node graph: one OS process per node, each a thin shell over ``borea_sim``.

sensors, navigation, guidance, control, plant_sim (and the MAVLink bridge) are built on the one node
base :class:`borea_ros.node.BoreaNode` and started with :func:`borea_ros.node.run_node`; the names are
re-exported here for the node modules. See docs/node_graph.md.
"""

from borea_ros.node import ERROR, OK, WARN, BoreaNode, run_node

__all__ = ["ERROR", "OK", "WARN", "BoreaNode", "run_node"]
