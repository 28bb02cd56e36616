"""Records the inputs of the controller's compiled systems on a blind stairs climb, for the
parity tests of their kernels (tests/*/test_*_parity.py):

    python tests/data/record_inputs.py        # writes tests/data/stairs_inputs.npz

stairs_blind_15cm from START to STOP [s] of simulated time, every controller tick (2 ms): each
input port of RECORDED_SYSTEMS, as seen by that tick's update, under "<system>/<port>" (one
row per tick), and each system's discrete state vectors at the first tick under
"<system>/state<i>".
"""

from pathlib import Path

import numpy as np

from quad_drake.common.rates import CONTROL_PERIOD
from quad_drake.scenario import load_scenario
from quad_drake.simulation.diagram_builder import make_diagram
from quad_drake.simulation.runner import prepare_simulator

START, STOP = 4.0, 4.8
RECORDED_SYSTEMS = ("state_estimator", "whole_body_controller", "swing_controller")
OUTPUT = Path(__file__).with_name("stairs_inputs.npz")


def main():
    scenario = load_scenario(scenario_name="stairs_blind_15cm")
    sim = make_diagram(scenario)
    simulator = prepare_simulator(scenario, sim)
    root = simulator.get_mutable_context()
    systems = [sim.controller.GetSubsystemByName(name) for name in RECORDED_SYSTEMS]
    records = {}
    simulator.Initialize()
    ticks = np.arange(round(START / CONTROL_PERIOD), round(STOP / CONTROL_PERIOD))
    for tick in ticks:
        # At the tick's time, before its updates: the inputs its updates see.
        simulator.AdvanceTo(tick * CONTROL_PERIOD)
        for system in systems:
            context = system.GetMyContextFromRoot(root)
            name = system.get_name()
            if tick == ticks[0]:
                for i in range(context.num_discrete_state_groups()):
                    records[f"{name}/state{i}"] = context.get_discrete_state(i).get_value().copy()
            for index in range(system.num_input_ports()):
                port = system.get_input_port(index)
                if port.HasValue(context):
                    value = port.Eval(context).copy()
                    records.setdefault(f"{name}/{port.get_name()}", []).append(value)
    np.savez_compressed(OUTPUT, **{key: np.asarray(value) for key, value in records.items()})
    print(f"wrote {OUTPUT}: {len(ticks)} ticks, {OUTPUT.stat().st_size / 1e3:.0f} kB")


if __name__ == "__main__":
    main()
