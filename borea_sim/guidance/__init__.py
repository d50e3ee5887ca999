"""Guidance (paper §4): minimum-time vertical and polynomial horizontal reference generators (18)–(22)."""
