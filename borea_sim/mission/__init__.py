"""Missions around the loop: scenarios in, flight log, metrics, figures and reports out."""
