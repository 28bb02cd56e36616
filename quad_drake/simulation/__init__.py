"""Simulation: the scenario's Diagram, fall monitoring, running and the report."""
