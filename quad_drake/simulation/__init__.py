"""Simulation, the composition root: the scenario's Diagram (diagram_builder), running it
(runner), the report, and what is read from a run's logs (footfalls, joint limits)."""
