"""Time windows: (start [s], end [s]) pairs, as the scenario's faults are given."""


def within(windows, time: float) -> bool:
    """Whether time [s] is inside one of the (start, end) windows (start included)."""
    return any(start <= time < end for start, end in windows)
