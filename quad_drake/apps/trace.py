"""Runs a scenario and prints what the robot did over a time window, one row per sample.

Each row: the base (x, height above the terrain beneath it, pitch, roll, all ground truth)
and, per leg, the planned and the detected contact (1/0), the foot's x, its sole's height
above the terrain under it, its sensed force and the x of its foothold. A leg whose knee
is at its joint limit is marked `!`. Then the intervals over the whole run (to the fall, if
any) in which a joint sat at a position limit for `--min-limit-duration` or longer
(quad_drake/simulation/joint_limits.py), and the run's verdict. This is how the stairs falls
of docs/stairs.md and docs/perception.md were read.

Example:
    python apps/trace.py --scenario stairs_perceptive_18cm --from 6.0 --to 7.0
    python apps/trace.py --scenario trial --from 7.5 --to 8.0 \
        --scenario-file out/sweep/trials/modified_h0.18_t14.scenario.yaml
"""

import argparse
import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw

from quad_drake.analysis.log_sampling import sample_log
from quad_drake.cli import add_scenario_arguments, fail, run_with_logs, scenario_from_arguments
from quad_drake.robot.model import KNEE_JOINTS, LEG_NAMES
from quad_drake.simulation.diagram_builder import make_diagram
from quad_drake.simulation.joint_limits import limit_intervals
from quad_drake.simulation.report import foot_positions_from_states, verdict

LOG_PERIOD_S = 0.002


def main(argv: list[str] | None = None) -> int:
    """python apps/trace.py (quad-trace): 0, or 2 on bad input."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_scenario_arguments(parser)
    parser.add_argument(
        "--from", dest="start", type=float, default=0.0, help="first row's time [s] (default 0)"
    )
    parser.add_argument(
        "--to",
        dest="end",
        type=float,
        default=None,
        help="last row's time [s] (default: the end of the run)",
    )
    parser.add_argument("--every", type=float, default=0.01, help="row spacing [s] (0.01)")
    parser.add_argument(
        "--limit-tolerance",
        type=float,
        default=0.01,
        help="a joint within this of a limit is at it [rad] (0.01)",
    )
    parser.add_argument(
        "--min-limit-duration",
        type=float,
        default=0.02,
        help="shortest interval at a limit listed [s] (0.02)",
    )
    args = parser.parse_args(argv)
    scenario = scenario_from_arguments(args)
    for name, value in (
        ("--from", args.start),
        ("--every", args.every),
        ("--limit-tolerance", args.limit_tolerance),
        ("--min-limit-duration", args.min_limit_duration),
    ):
        if not math.isfinite(value) or value < 0:
            fail(f"{name}: must be a finite number >= 0, got {value}")
    if not args.every > 0:
        fail(f"--every: must be > 0 s, got {args.every}")
    if args.end is not None and not args.end > args.start:
        fail(f"--to: must be after --from ({args.start} s), got {args.end}")
    if scenario.controller.mode != "locomotion":
        fail(
            f"scenario '{args.scenario}': controller.mode must be locomotion (the trace "
            "reads the gait's planned contacts and footholds)"
        )

    report, logs = run_with_logs(args, scenario, log_period=LOG_PERIOD_S)
    sim = make_diagram(scenario)
    robot, index_maps, terrain = sim.robot, sim.index_maps, scenario.terrain
    last = report["fall_time_s"] if report["fell"] else logs["state_t"][-1]
    end = min(last, args.end) if args.end is not None else last
    times = np.arange(args.start, end + 1e-9, args.every)
    if not times.size:
        fail(f"--from: {args.start} s is after the run's end ({last:.2f} s)")

    states = sample_log(logs, "state", times)
    q = states[:, : index_maps.nq]
    p_WF = foot_positions_from_states(sim.plant, sim.model_instance, robot.foot_frame_names, q)
    # The knee's upper limit is the straight leg (A1: -0.916 rad).
    straight = (
        np.abs(
            index_maps.joint_positions(q)[:, KNEE_JOINTS] - robot.joint_upper_limits[KNEE_JOINTS]
        )
        <= args.limit_tolerance
    )
    planned = sample_log(logs, "planned_contact", times)
    detected = sample_log(logs, "detected_contact", times)
    forces = sample_log(logs, "foot_forces", times)
    footholds = sample_log(logs, "footholds", times).reshape(-1, 4, 3)

    header = f"{'t [s]':>6} {'x':>6} {'h':>6} {'pitch':>6} {'roll':>6} |"
    for leg in LEG_NAMES:
        header += f" {leg} pc  {'x':>5} {'sole':>5} {'F':>4} {'to x':>5} |"
    print(header)
    for row, t in enumerate(times):
        quaternion_wxyz, p_WB = index_maps.base_pose(q[row])
        rpy = RollPitchYaw(Quaternion(quaternion_wxyz / np.linalg.norm(quaternion_wxyz)))
        clearance = p_WB[2] - float(np.asarray(terrain.height_at(p_WB[0], p_WB[1])))
        line = (
            f"{t:6.2f} {p_WB[0]:6.3f} {clearance:6.3f} {rpy.pitch_angle():+6.2f} "
            f"{rpy.roll_angle():+6.2f} |"
        )
        for leg in range(4):
            foot = p_WF[row, leg]
            sole = (
                foot[2] - robot.foot_radius - float(np.asarray(terrain.height_at(foot[0], foot[1])))
            )
            line += (
                f"    {int(planned[row, leg] > 0.5)}{int(detected[row, leg] > 0.5)}"
                f"{'!' if straight[row, leg] else ' '}{foot[0]:5.2f} {100 * sole:+5.1f} "
                f"{forces[row, leg]:4.0f} {footholds[row, leg, 0]:5.2f} |"
            )
        print(line)

    run = logs["state_t"] <= last + 1e-9
    all_joints = index_maps.joint_positions(logs["state"][run, : index_maps.nq])
    intervals = limit_intervals(
        logs["state_t"][run],
        all_joints,
        robot.joint_lower_limits,
        robot.joint_upper_limits,
        tolerance=args.limit_tolerance,
        min_duration=args.min_limit_duration,
    )
    print(f"joints at a position limit for {args.min_limit_duration} s or longer: {len(intervals)}")
    for interval in intervals:
        print(
            f"  {interval.start:6.3f}-{interval.end:6.3f} s  {interval.leg} "
            f"{interval.joint} {interval.bound} limit ({interval.duration:.3f} s)"
        )
    print(verdict(report))
    return 0
