"""Developer tools beside the product: ``borea bench`` (:mod:`borea_tools.bench`), the test and benchmark
harness that drives the product from outside (:mod:`borea_tools.harness`), and the structure counts of
docs/architecture.md (:mod:`borea_tools.architecture`). Nothing in ``borea_sim`` imports this package;
``borea_ros.cli`` only dispatches ``borea bench`` to it."""
