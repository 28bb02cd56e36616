"""Compiles the controller's kernels (quad_drake/common/compiled.py) into numba's on-disk
cache, so the first run after an install starts as fast as every later one:

    python -m quad_drake.simulation.compile_kernels     (apps/install.sh runs it)

It simulates the main job's scenario for a few controller ticks: every kernel the Diagram
calls is compiled for exactly the argument types it is called with.
"""

import time

from quad_drake.scenario import load_scenario
from quad_drake.simulation.diagram_builder import make_diagram
from quad_drake.simulation.runner import prepare_simulator

SCENARIO = "stairs_blind_15cm"
SECONDS = 0.02
"""[s] Simulated: ten controller ticks."""


def compile_kernels() -> float:
    """Runs SCENARIO for SECONDS; returns the wall time it took [s] (mostly compiling, on a
    cold cache)."""
    start = time.perf_counter()
    scenario = load_scenario(scenario_name=SCENARIO)
    sim = make_diagram(scenario)
    simulator = prepare_simulator(scenario, sim)
    simulator.Initialize()
    simulator.AdvanceTo(SECONDS)
    return time.perf_counter() - start


if __name__ == "__main__":
    print(
        f"compile_kernels: the controller's kernels are compiled and cached ({compile_kernels():.1f} s)"
    )
