"""The plant (paper §2): rigid-body CoM and attitude dynamics (3)–(7), rotors (6), rotor drag and wind."""
