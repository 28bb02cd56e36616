"""The controller's rate, in one place."""

CONTROL_PERIOD = 0.002
"""[s] The default period of every 500 Hz controller component (the paper's low-level loop;
the YAML key controller.period)."""
