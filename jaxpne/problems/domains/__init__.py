"""Shipped PDDL domains and the problem generators of the bearing readings (readings.py)."""
