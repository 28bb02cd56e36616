"""The command-line contract every app shares (docs/architecture.md, "The apps").

    --scenario NAME [--scenario-file F] [--scenario-text YAML] [--duration S] [--seed N]
    [--meshcat | --no-meshcat] [--html PATH] [--report PATH] [--logs PATH] [--mcap PATH]
    [--quiet]

Bad input exits with status 2 and one line naming what is wrong; no traceback.
"""

import argparse
import math
import sys
from pathlib import Path

from quad_drake.common.config_loading import ConfigError


def add_scenario_selection(
    parser: argparse.ArgumentParser,
    *,
    default_scenario: str | None = None,
    scenario_help: str = "name of a scenario in the scenario file",
    text_example: str = "robot: {name: go1}",
):
    """--scenario, --scenario-file and --scenario-text: which scenario, from which file,
    with which YAML merged over it."""
    parser.add_argument(
        "--scenario",
        default=default_scenario,
        required=default_scenario is None,
        help=scenario_help,
    )
    parser.add_argument(
        "--scenario-file",
        type=Path,
        default=None,
        help="YAML file of named scenarios (default: apps/scenarios.yaml)",
    )
    parser.add_argument(
        "--scenario-text",
        default="",
        help=f"YAML merged over the named scenario, e.g. '{text_example}'",
    )


def add_scenario_arguments(
    parser: argparse.ArgumentParser, *, default_scenario=None, meshcat_default=False
):
    """The run flags of the module docstring."""
    add_scenario_selection(parser, default_scenario=default_scenario)
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated seconds (default: the scenario's duration)",
    )
    parser.add_argument("--seed", type=int, default=None, help="random seed (default: scenario's)")
    parser.add_argument(
        "--meshcat",
        dest="meshcat",
        action="store_true",
        default=meshcat_default,
        help="serve the 3D view in the browser (prints the URL)",
    )
    parser.add_argument(
        "--no-meshcat", dest="meshcat", action="store_false", help="no browser view"
    )
    parser.add_argument(
        "--html", type=Path, default=None, help="write a self-contained Meshcat replay (HTML) here"
    )
    parser.add_argument("--report", type=Path, default=None, help="write the report JSON here")
    parser.add_argument(
        "--logs",
        type=Path,
        default=None,
        help="write every logged signal (state, contacts, forces, torques, "
        "references) to this .npz, each with its column names",
    )
    parser.add_argument(
        "--mcap",
        type=Path,
        default=None,
        help="write the run as an MCAP file Foxglove opens (poses, joints, contacts, the "
        "MPC's plan, footholds, terrain, the report)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def add_backend_arguments(parser: argparse.ArgumentParser):
    """--backend and --address: where a batch's trials run (analysis/process_pool.py)."""
    parser.add_argument(
        "--backend",
        default="pool",
        help="pool (this machine's processes, the default) or ray (a Ray cluster: "
        'pip install -e ".[cluster]")',
    )
    parser.add_argument(
        "--address",
        default=None,
        help="with --backend ray: the cluster's address (auto, or HOST:PORT); default: a "
        "local Ray of --workers CPUs",
    )


def backend_from_arguments(args) -> tuple[str, str | None]:
    """(backend, address) of the arguments (exits 2 on bad input)."""
    from quad_drake.analysis.process_pool import BACKENDS, ray_available

    if args.backend not in BACKENDS:
        fail(f"--backend: one of {', '.join(BACKENDS)}, got {args.backend!r}")
    if args.address is not None and args.backend != "ray":
        fail("--address: only with --backend ray")
    if args.backend == "ray" and not ray_available():
        fail('--backend: ray is not installed (pip install -e ".[cluster]")')
    return args.backend, args.address


INTERRUPTED = 130
"""The apps' exit status when Ctrl-C ended a run (the shell's 128 + SIGINT); the report
and replay of what ran are written first."""


def fail(message: str):
    """One clear line on stderr and exit status 2."""
    print(f"error: {message}", file=sys.stderr)
    raise SystemExit(2)


def scenario_from_arguments(args):
    """The validated Scenario the arguments name (exits 2 on bad input)."""
    from quad_drake.scenario import load_scenario

    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        fail(f"--duration: must be a finite number > 0 s, got {args.duration}")
    try:
        scenario = load_scenario(
            scenario_name=args.scenario,
            scenario_file=args.scenario_file,
            scenario_text=args.scenario_text,
        )
    except ConfigError as error:
        fail(str(error))
    if args.seed is not None:
        scenario.seed = args.seed  # the flag wins over the YAML
    if args.duration is not None:
        scenario.duration = args.duration
    return scenario


def number_list(text: str, *, flag: str, example: str, in_range, range_text: str) -> list:
    """The distinct numbers of a comma list (empty items skipped), in the order given; exits
    2 naming `flag` on a non-number or a value for which in_range(value) is false."""
    values = []
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        try:
            value = float(item)
        except ValueError:
            fail(f"{flag}: '{item}' is not a number (expected a comma list, e.g. {example})")
        if not (math.isfinite(value) and in_range(value)):
            fail(f"{flag}: {item} is outside {range_text}")
        if value not in values:
            values.append(value)
    return values


def run_with_logs(args, scenario, *, log_period: float):
    """(report, logs) of running `scenario` as the scenario arguments ask (--meshcat,
    --html, --report, --logs, --quiet), logged every `log_period` [s]; logs is a dict of
    the logged signals (written to --logs if given, else to a scratch file)."""
    import tempfile

    import numpy as np

    from quad_drake.simulation.runner import RunOptions, progress_mode, run_scenario
    from quad_drake.visualization.meshcat_server import start_meshcat

    meshcat = start_meshcat(announce=args.meshcat) if args.meshcat or args.html else None
    with tempfile.TemporaryDirectory() as scratch:
        logs_path = args.logs or Path(scratch) / "logs.npz"
        report = run_scenario(
            scenario,
            args.scenario,
            RunOptions(
                meshcat=meshcat,
                html_path=args.html,
                logs_path=logs_path,
                mcap_path=args.mcap,
                report_path=args.report,
                log_period=log_period,
                progress=progress_mode(quiet=args.quiet),
            ),
        )
        with np.load(logs_path) as logs:
            return report, dict(logs)
