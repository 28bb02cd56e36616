"""Simulates one named scenario and writes its report, replay and resolved scenario.

Example:
    python apps/simulate.py --scenario stand --duration 5 --no-meshcat --report out/r.json
"""

import argparse
import json

from quad_drake.cli import INTERRUPTED, add_scenario_arguments, scenario_from_arguments
from quad_drake.simulation.report import verdict
from quad_drake.simulation.runner import RunOptions, progress_mode, run_scenario
from quad_drake.visualization.meshcat_server import start_meshcat


def run(*, scenario, name: str, options: RunOptions) -> dict:
    """The report of running the scenario under that name (simulation.runner)."""
    return run_scenario(scenario, name, options)


def main(argv: list[str] | None = None) -> int:
    """python apps/simulate.py (quad-simulate): 0 when the run met its goal, 1 when it did not (a fall, or the
    goal not reached), 2 on bad input."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_scenario_arguments(parser)
    parser.add_argument(
        "--realtime", action="store_true", help="pace the simulation at real time (for watching)"
    )
    args = parser.parse_args(argv)
    scenario = scenario_from_arguments(args)
    meshcat = None
    if args.meshcat or args.html:
        meshcat = start_meshcat(announce=args.meshcat)
    options = RunOptions(
        meshcat=meshcat,
        html_path=args.html,
        report_path=args.report,
        logs_path=args.logs,
        mcap_path=args.mcap,
        realtime_rate=1.0 if args.realtime else 0.0,
        progress=progress_mode(quiet=args.quiet),
    )
    report = run(scenario=scenario, name=args.scenario, options=options)
    print(verdict(report))
    if args.report:
        print(f"report: {args.report}")
    if args.html:
        print(f"replay: {args.html}")
    if not args.report and not args.html:
        print(json.dumps({key: report[key] for key in ("fell", "success", "sim_time_s")}))
    if report.get("interrupted"):
        return INTERRUPTED
    return 0 if report["success"] else 1
