"""Control (paper §6): the EMC control law (27), feedback linearisation, dispatching (8)–(9)."""
