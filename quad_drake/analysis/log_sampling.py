"""Logged signals read at chosen instants."""

import numpy as np


def sample_log(logs: dict, name: str, times: np.ndarray) -> np.ndarray:
    """Rows of the logged signal `name` (logs[name], its sample times [s] in
    logs[name + "_t"]) at the last logged instant at or before each of times [s]."""
    index = np.searchsorted(logs[f"{name}_t"], times + 1e-9, side="right") - 1
    return logs[name][np.clip(index, 0, None)]
