"""The main job: the A1 at the stairs, in the browser, at real-time pace.

Starts Meshcat (prints its URL), simulates the default stairs scenario at real time so a
person can watch, writes the HTML replay and the report, prints where they are and a
one-line verdict. Interactive: keeps the page served until Enter or Ctrl-C; not a terminal:
exits when done.

The default scenario is stairs_blind_15cm: the A1 trots at 0.3 m/s onto five 15 cm steps
and climbs them blind, on the flight its feet have found, with the paper's modifications
and ours (docs/stairs.md); the run ends a second after the robot stands past the top step
(success) or at a fall. Compare MIT's baseline with
--scenario-text "controller: {baseline: true}".

    python apps/stairs.py [--scenario NAME] [--out DIR] [--fast] [other simulate flags]
"""

import argparse
import sys
from pathlib import Path

from quad_drake.cli import INTERRUPTED, add_scenario_arguments, scenario_from_arguments
from quad_drake.simulation.report import verdict
from quad_drake.simulation.runner import RunOptions, progress_mode, run_scenario
from quad_drake.visualization.meshcat_server import start_meshcat

DEFAULT_SCENARIO = "stairs_blind_15cm"


def run(*, scenario, name: str, options: RunOptions) -> dict:
    """The report of running the scenario under that name (simulation.runner)."""
    return run_scenario(scenario, name, options)


def main(argv: list[str] | None = None) -> int:
    """python apps/stairs.py (quad-stairs): 0 when the run met its goal, 1 when it did not (a fall, or the
    goal not reached), 2 on bad input."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_scenario_arguments(parser, default_scenario=DEFAULT_SCENARIO, meshcat_default=True)
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("out"),
        help="folder for the replay, report and resolved scenario",
    )
    parser.add_argument("--fast", action="store_true", help="do not pace at real time")
    args = parser.parse_args(argv)
    scenario = scenario_from_arguments(args)
    html_path = args.html or args.out / f"{args.scenario}.html"
    report_path = args.report or args.out / f"{args.scenario}.json"
    meshcat = start_meshcat(announce=args.meshcat)
    interactive = sys.stdin.isatty() and sys.stdout.isatty()
    options = RunOptions(
        meshcat=meshcat,
        html_path=html_path,
        report_path=report_path,
        logs_path=args.logs,
        mcap_path=args.mcap,
        realtime_rate=0.0 if args.fast else 1.0,
        progress=progress_mode(quiet=args.quiet),
    )
    report = run(scenario=scenario, name=args.scenario, options=options)
    print(f"replay: {html_path}")
    print(f"report: {report_path}")
    print(verdict(report))
    if interactive and args.meshcat:
        try:
            input(f"Meshcat still serving at {meshcat.web_url()} - press Enter to quit. ")
        except (KeyboardInterrupt, EOFError):
            print()
    if report.get("interrupted"):
        return INTERRUPTED
    return 0 if report["success"] else 1
