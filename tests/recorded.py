"""The recorded controller inputs of tests/data/stairs_inputs.npz (tests/data/record_inputs.py)."""

import functools
from pathlib import Path

import numpy as np

RECORDING = Path(__file__).with_name("data") / "stairs_inputs.npz"


@functools.cache
def recorded_inputs(system: str) -> dict:
    """{port or state<i>: array} of one recorded system (inputs: one row per tick)."""
    with np.load(RECORDING) as data:
        prefix = f"{system}/"
        return {key[len(prefix) :]: data[key] for key in data.files if key.startswith(prefix)}
