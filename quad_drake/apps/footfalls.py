"""Runs a stairs scenario and lists where every foot came down against the step noses.

Each touchdown the contact detector reports is placed against the nearest riser and
classed tread, nose (on the nose's corner) or riser_face (against the riser below the
nose); quad_drake/simulation/footfalls.py defines them. Prints one row per footfall and the
counts per kind for the front and the hind feet, then the run's verdict.

Example:
    python apps/footfalls.py --scenario stairs_blind_15cm [--csv out/footfalls.csv]
    python apps/footfalls.py --scenario trial \
        --scenario-file out/sweep/trials/modified_h0.15_t03.scenario.yaml
"""

import argparse
import csv
import dataclasses
from pathlib import Path

from quad_drake.analysis.footfall_counts import footfall_counts
from quad_drake.cli import add_scenario_arguments, fail, run_with_logs, scenario_from_arguments
from quad_drake.simulation.diagram_builder import make_diagram
from quad_drake.simulation.footfalls import FOOTFALL_KINDS, Footfall, footfalls
from quad_drake.simulation.report import foot_positions_from_states, verdict
from quad_drake.terrain.terrains import Stairs

# Contact edges are read from the logs, so they are logged at the controller's rate.
LOG_PERIOD_S = 0.002


def main(argv: list[str] | None = None) -> int:
    """python apps/footfalls.py (quad-footfalls): 0, or 2 on bad input."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_scenario_arguments(parser)
    parser.add_argument("--csv", type=Path, default=None, help="write the footfalls here")
    args = parser.parse_args(argv)
    scenario = scenario_from_arguments(args)
    if not isinstance(scenario.terrain, Stairs):
        fail(
            f"scenario '{args.scenario}': terrain must be !Stairs (footfalls are placed "
            f"against step noses), got {type(scenario.terrain).__name__}"
        )
    if scenario.controller.mode != "locomotion":
        fail(
            f"scenario '{args.scenario}': controller.mode must be locomotion (a standing "
            "robot has no footfalls)"
        )
    report, logs = run_with_logs(args, scenario, log_period=LOG_PERIOD_S)
    states, contact, times = logs["state"], logs["detected_contact"], logs["state_t"]
    sim = make_diagram(scenario)
    p_WF = foot_positions_from_states(
        sim.plant, sim.model_instance, sim.robot.foot_frame_names, states
    )
    # The detector's log and the state's share the period; align on the shorter.
    count = min(len(times), len(contact))
    falls = footfalls(
        scenario.terrain, times[:count], p_WF[:count], contact[:count], sim.robot.foot_radius
    )
    if report["fell"]:
        # The logs run on to the end of the simulator's last step.
        falls = [fall for fall in falls if fall.time <= report["fall_time_s"]]
    print(
        f"{'time [s]':>8}  leg  {'kind':<10}  riser  {'u_nose [cm]':>11}  "
        f"{'sole above ground [cm]':>22}"
    )
    for fall in falls:
        print(
            f"{fall.time:8.3f}  {fall.leg:<3}  {fall.kind:<10}  {fall.riser:5d}  "
            f"{100 * fall.u_nose:+11.1f}  {100 * fall.sole_above_ground:+22.1f}"
        )
    for group, counts in footfall_counts(falls).items():
        print(f"{group}: " + ", ".join(f"{counts[kind]} {kind}" for kind in FOOTFALL_KINDS))
    print(verdict(report))
    if args.csv:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with args.csv.open("w", newline="") as stream:
            writer = csv.DictWriter(
                stream, fieldnames=[field.name for field in dataclasses.fields(Footfall)]
            )
            writer.writeheader()
            for fall in falls:
                writer.writerow(dataclasses.asdict(fall))
        print(f"footfalls: {args.csv}")
    return 0
