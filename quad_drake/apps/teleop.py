"""Drive the robot live from the browser: the paper's operator joystick.

Opens the Meshcat page (prints its URL). With a gamepad connected to the browser: left
stick forward/sideways, right stick yaw. Or the keys (buttons on the page): W/S forward and
back, A/D left and right, Q/E turn, space stops. The simulation starts when the page's
Start button is clicked (or Enter pressed there): the click proves the page has loaded its
controls, so no key press is lost to a page still loading. It then runs at real time until
the duration ends or Ctrl-C, and writes the report if asked.

    python apps/teleop.py [--scenario teleop] [--duration S] [--report PATH]
"""

import argparse

from quad_drake.cli import add_scenario_arguments, fail, scenario_from_arguments
from quad_drake.planning.commands import Teleop
from quad_drake.simulation.report import verdict
from quad_drake.simulation.runner import RunOptions, progress_mode, run_scenario
from quad_drake.visualization.meshcat_server import start_meshcat, wait_for_start


def run(*, scenario, name: str, options: RunOptions) -> dict:
    """The report of running the scenario under that name (simulation.runner)."""
    return run_scenario(scenario, name, options)


def main(argv: list[str] | None = None) -> int:
    """python apps/teleop.py (quad-teleop): 0, or 2 on bad input."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_scenario_arguments(parser, default_scenario="teleop", meshcat_default=True)
    args = parser.parse_args(argv)
    scenario = scenario_from_arguments(args)
    if not isinstance(scenario.command, Teleop):
        fail(
            f"--scenario: '{args.scenario}' is not driven from the browser "
            "(its command must be !Teleop)"
        )
    meshcat = start_meshcat(announce=True)
    print(
        f"Open {meshcat.web_url()} and click Start (or press Enter on the page) once it "
        "has loaded; the robot waits until then (Ctrl-C quits).",
        flush=True,
    )
    try:
        wait_for_start(meshcat)
    except KeyboardInterrupt:
        print("\nstopped before the start")
        return 0
    print(
        "Started. Keys (on the page): W/S forward/back, A/D left/right, Q/E turn, space "
        "stop (or a gamepad).",
        flush=True,
    )
    options = RunOptions(
        meshcat=meshcat,
        html_path=args.html,
        report_path=args.report,
        logs_path=args.logs,
        mcap_path=args.mcap,
        realtime_rate=1.0,
        progress=progress_mode(quiet=args.quiet),
    )
    try:
        report = run(scenario=scenario, name=args.scenario, options=options)
        print(verdict(report))
    except KeyboardInterrupt:
        print("\nstopped")
    return 0
