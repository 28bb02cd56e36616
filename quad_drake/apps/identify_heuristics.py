"""Identifies the pitch/roll velocity heuristics (paper section 3.3) on flat ground.

    python apps/identify_heuristics.py [--scenario trot_flat] [--scenario-text YAML]
        [--vx 0.0,0.2,0.4,0.6,0.8] [--vy -0.3,-0.15,0.0,0.15,0.3] [--duration 6]
        [--settle 2] [--workers N] [--out FILE | --write-model]

The paper's experiment: linear motion on a flat horizontal surface at several constant
speeds, first along X, then along Y, with the heuristics off; the body's mean pitch (X runs)
and mean roll (Y runs) are linear in the desired speed, and least squares gives

    pitch = k_vx * vx_d + k_ox        roll = k_vy * vy_d + k_oy

(the paper's A1: k_vx = 0.072, k_ox = 0.047, k_vy = -0.33, k_oy = 0.00027).

Each speed is one run of the scenario (its command replaced by !ConstantVelocity {vx, vy}
from --start-time on; controller.pitch_roll_heuristics and controller.walking_plane off, so
the reference is level) for --duration simulated seconds; the angles are averaged over
[start + settle, duration] from the plant's true base orientation (Drake RollPitchYaw:
pitch > 0 nose down, roll > 0 left side up). Runs that fell are skipped and listed. The
(0, 0) run serves both experiments. Runs go to a 'spawn' process pool, one run per task.

Sign: the fit is made to the measured angles (the drift: slope and intercept), and the
coefficients written are their negatives, the correction. The paper adds psi~ = k_vx vx + k_ox
to the reference so that "the actual robot body pitch angle holds around zero" (Fig. 5a);
the drift behaves as a bias on top of the reference, so only the negated fit does that.
Measured on the A1 without WBIC (J^T f legs): vx 0.6 m/s pitch +0.109 rad with no
correction, +0.229 with the fit added as is, -0.011 with the negated fit; vy 0.3 m/s roll
-0.173, -0.414, +0.070. (The paper's text fits k to the inclination and adds it; taken
literally that doubles the tilt, so this tool writes the correction.)

Writes FILE (default out/heuristics/<robot>/heuristics.yaml: {k_vx, k_ox, k_vy, k_oy};
comments give R^2, the speeds, the scenario, the robot and the command) and FILE's stem +
.samples.json (every run's numbers). The controller loads models/<robot>/heuristics.yaml
when controller.pitch_roll_heuristics is on (controller.heuristics_file: robot), and every
stairs rate was measured with the committed one: --write-model writes the fit there (the
samples then go to out/heuristics/<robot>/), changing every later run with the heuristics;
or try a fit with controller: {heuristics_file: FILE}.
"""

import argparse
import os
import shlex
import sys
import time
from pathlib import Path

from quad_drake.analysis.heuristics_fit import (
    experiment,
    heuristics_yaml_text,
    identify_heuristics,
    paper_comparison,
)
from quad_drake.analysis.heuristics_outputs import print_table, write_outputs
from quad_drake.analysis.heuristics_runs import level_reference_scenario, measure_attitude
from quad_drake.analysis.process_pool import results_as_completed

DEFAULT_VX = "0.0,0.2,0.4,0.6,0.8"
DEFAULT_VY = "-0.3,-0.15,0.0,0.15,0.3"


def parse_speeds(text: str, flag: str) -> list[float]:
    """The comma list of speeds [m/s] of --vx or --vy (empty: that experiment is skipped;
    exits 2 on bad input)."""
    from quad_drake.cli import fail, number_list

    limit = 3.0 if flag == "--vx" else 2.0  # what ConstantVelocity.validate accepts
    values = number_list(
        text,
        flag=flag,
        example="0,0.2,0.4",
        in_range=lambda value: abs(value) <= limit,
        range_text=f"[-{limit}, {limit}] m/s",
    )
    if len(values) == 1:
        fail(
            f"{flag}: one speed ({values[0]}) cannot give a line; give two or more, "
            "or '' to skip this experiment"
        )
    return values


def output_paths(
    robot: str, *, out: Path | None = None, write_model: bool = False
) -> tuple[Path, Path]:
    """(the heuristics YAML, its samples JSON) to write: next to each other at `out`; by
    default under out/heuristics/<robot>/ (relative to the working directory, never the
    checkout's tracked files); with write_model, the YAML is the controller's
    models/<robot>/heuristics.yaml and the samples stay under out/heuristics/<robot>/."""
    from quad_drake import MODELS_DIR

    if out is not None:
        out = Path(out)
        return out, out.with_name(out.stem + ".samples.json")
    folder = Path("out") / "heuristics" / robot
    samples = folder / "heuristics.samples.json"
    if write_model:
        return MODELS_DIR / robot / "heuristics.yaml", samples
    return folder / "heuristics.yaml", samples


def run(
    *,
    scenario_name: str = "trot_flat",
    scenario_file: Path | None = None,
    scenario_text: str = "",
    vx_speeds: list[float] | None = None,
    vy_speeds: list[float] | None = None,
    duration: float = 6.0,
    start_time: float = 1.5,
    settle: float = 2.0,
    workers: int | None = None,
    out: Path | None = None,
    write_model: bool = False,
    command_line: str = "python apps/identify_heuristics.py",
) -> dict:
    """Runs the experiments, fits, prints the table and writes the YAML and its samples
    JSON where output_paths says (times in s; exits 2 on bad input). Returns
    {"fit": identify_heuristics(...), "runs": [...], "out": Path, "samples": Path}."""
    from quad_drake.cli import fail
    from quad_drake.common.config_loading import ConfigError, dump_typed
    from quad_drake.planning.pitch_roll_heuristics import PitchRollHeuristics
    from quad_drake.scenario import load_scenario
    from quad_drake.terrain.terrains import Flat

    vx_speeds = [float(v) for v in (vx_speeds if vx_speeds is not None else DEFAULT_VX.split(","))]
    vy_speeds = [float(v) for v in (vy_speeds if vy_speeds is not None else DEFAULT_VY.split(","))]
    if not vx_speeds and not vy_speeds:
        fail("--vx/--vy: both empty, nothing to identify")
    if start_time < 0:
        fail(f"--start-time: must be >= 0, got {start_time}")
    if settle < 0:
        fail(f"--settle: must be >= 0, got {settle}")
    if duration <= start_time + settle:
        fail(
            f"--duration: {duration} s leaves no measurement window after --start-time "
            f"{start_time} + --settle {settle} s"
        )
    if workers is not None and workers < 1:
        fail(f"--workers: must be >= 1, got {workers}")
    if write_model and out is not None:
        fail("--write-model: writes models/<robot>/heuristics.yaml; give it or --out, not both")
    try:
        base = load_scenario(
            scenario_name=scenario_name, scenario_file=scenario_file, scenario_text=scenario_text
        )
    except ConfigError as error:
        fail(str(error))
    if base.controller.mode != "locomotion":
        fail(
            f"--scenario: {scenario_name} uses controller.mode {base.controller.mode}; "
            "the identification needs the locomotion controller"
        )
    if not isinstance(base.terrain, Flat):
        fail(
            f"--scenario: {scenario_name} has terrain !{type(base.terrain).__name__}; the "
            "identification is defined on !Flat ground"
        )
    robot = base.robot.name
    out, samples_path = output_paths(robot, out=out, write_model=write_model)

    keys = [(v, 0.0) for v in vx_speeds] + [(0.0, v) for v in vy_speeds]
    keys = list(dict.fromkeys(keys))  # (0, 0) serves both experiments
    tasks = []
    for vx, vy in keys:
        configured = level_reference_scenario(
            base, vx=vx, vy=vy, start_time=start_time, duration=duration
        )
        try:
            configured.validate()
        except ConfigError as error:
            fail(str(error))
        tasks.append(
            {
                "scenario_yaml": dump_typed(configured),
                "vx": vx,
                "vy": vy,
                "measure_from": start_time + settle,
            }
        )
    workers = min(workers or os.cpu_count() or 1, len(tasks))
    print(
        f"identifying heuristics: scenario {scenario_name}, robot {robot}, "
        f"wbic {base.controller.wbic}, {len(tasks)} runs x {duration:g} s on {workers} "
        f"worker(s); measuring over [{start_time + settle:g}, {duration:g}] s",
        flush=True,
    )
    wall_start = time.perf_counter()
    results = []
    for result in results_as_completed(
        measure_attitude, tasks, workers=workers, max_tasks_per_child=1
    ):
        results.append(result)
        if workers == 1:
            print(f"  done vx={result['vx']:g} vy={result['vy']:g}", flush=True)
        else:
            print(
                f"  done vx={result['vx']:g} vy={result['vy']:g} ({result['wall_time_s']:.1f} s)",
                flush=True,
            )
    wall_time = time.perf_counter() - wall_start
    runs = {(r["vx"], r["vy"]): r for r in results}

    samples = []
    for axis, speeds in (("x", vx_speeds), ("y", vy_speeds)):
        for speed in speeds:
            run_ = runs[(speed, 0.0) if axis == "x" else (0.0, speed)]
            samples.append({"axis": axis, "speed": speed, **run_})
    fit = identify_heuristics(samples)

    print()
    print_table(runs, vx_speeds, vy_speeds)
    print()
    for axis in ("x", "y"):
        entry, names = fit[axis], experiment(axis)
        if entry["identified"]:
            print(
                f"drift {names.angle} = {entry['slope']:+.5f} {names.speed} "
                f"{entry['intercept']:+.5f}   R^2 = {entry['r_squared']:.4f} "
                f"({len(entry['speeds'])} speeds)  ->  correction {names.slope} = "
                f"{-entry['slope']:+.5f} rad s/m, {names.intercept} = "
                f"{-entry['intercept']:+.5f} rad"
            )
        elif vx_speeds if axis == "x" else vy_speeds:
            print(f"{names.slope}, {names.intercept}: not identified ({entry['reason']})")
    print(paper_comparison(fit["heuristics"]))
    skipped = [f"vx={r['vx']:g} vy={r['vy']:g}" for r in results if r["fell"]]
    if skipped:
        print(f"skipped (fell): {', '.join(skipped)}")
    try:
        PitchRollHeuristics(**fit["heuristics"]).validate()
    except ValueError as error:
        print(f"warning: the fitted values would not load as controller.heuristics ({error})")

    controller_note = (
        "WBIC" if base.controller.wbic else "leg controller (no WBIC)"
    ) + f", estimator {base.controller.estimator}"
    plant = base.plant_config
    plant_note = (
        f"{1e3 * plant.time_step:g} ms step, {plant.contact_model} contact, "
        f"{plant.discrete_contact_approximation} approximation"
    )
    write_outputs(
        out=out,
        samples_path=samples_path,
        yaml_text=heuristics_yaml_text(
            fit=fit,
            scenario_name=scenario_name,
            robot=robot,
            vx_speeds=vx_speeds,
            vy_speeds=vy_speeds,
            skipped=skipped,
            command=command_line,
            controller_note=controller_note,
            plant_note=plant_note,
        ),
        samples_record={
            "command": command_line,
            "scenario": scenario_name,
            "scenario_text": scenario_text,
            "robot": robot,
            "wbic": base.controller.wbic,
            "plant": plant_note,
            "duration_s": duration,
            "start_time_s": start_time,
            "measure_from_s": start_time + settle,
            "wall_time_s": wall_time,
            "fit": fit,
            "samples": samples,
        },
    )
    print(f"wrote {out} and {samples_path} ({wall_time:.0f} s wall)")
    if write_model:
        print(
            f"the controller loads {out} (controller.heuristics_file: robot) when "
            "controller.pitch_roll_heuristics is on: every later run with the heuristics "
            "uses these coefficients"
        )
    else:
        print(
            f"models/{robot}/heuristics.yaml, the controller's, is unchanged: try this fit "
            f"with --scenario-text 'controller: {{pitch_roll_heuristics: true, "
            f"heuristics_file: {out}}}', or write it there with --write-model"
        )
    return {"fit": fit, "runs": results, "out": out, "samples": samples_path}


def join_negative_lists(argv: list[str]) -> list[str]:
    """'--vy -0.3,0.3' as '--vy=-0.3,0.3' (argparse would read -0.3,0.3 as an option)."""
    joined, index = [], 0
    while index < len(argv):
        item = argv[index]
        following = argv[index + 1] if index + 1 < len(argv) else ""
        if (
            item in ("--vx", "--vy")
            and following.startswith("-")
            and following[1:2] in tuple("0123456789.")
        ):
            joined.append(f"{item}={following}")
            index += 2
            continue
        joined.append(item)
        index += 1
    return joined


def main(argv: list[str] | None = None) -> int:
    """python apps/identify_heuristics.py (quad-identify-heuristics): 0, or 2 on bad input."""
    from quad_drake.cli import add_scenario_selection

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_scenario_selection(
        parser,
        default_scenario="trot_flat",
        scenario_help="scenario whose robot and controller are identified (its command is "
        "replaced; default trot_flat)",
        text_example="controller: {wbic: false}",
    )
    parser.add_argument(
        "--vx",
        default=DEFAULT_VX,
        help=f"X experiment speeds [m/s], comma list ('' skips; default {DEFAULT_VX})",
    )
    parser.add_argument(
        "--vy",
        default=DEFAULT_VY,
        help=f"Y experiment speeds [m/s], comma list ('' skips; default {DEFAULT_VY})",
    )
    parser.add_argument(
        "--duration", type=float, default=6.0, help="simulated seconds per run (default 6)"
    )
    parser.add_argument(
        "--start-time", type=float, default=1.5, help="the command starts here [s] (default 1.5)"
    )
    parser.add_argument(
        "--settle", type=float, default=2.0, help="measure from start time + settle [s] (default 2)"
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="parallel runs (default: os.cpu_count())"
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="YAML to write (default out/heuristics/<robot>/heuristics.yaml); "
        "the samples go next to it as <stem>.samples.json",
    )
    parser.add_argument(
        "--write-model",
        action="store_true",
        help="write models/<robot>/heuristics.yaml, the file the controller "
        "loads (a tracked file: every later run with the heuristics "
        "changes)",
    )
    args = parser.parse_args(join_negative_lists(argv))
    vx_speeds = parse_speeds(args.vx, "--vx")
    vy_speeds = parse_speeds(args.vy, "--vy")
    run(
        scenario_name=args.scenario,
        scenario_file=args.scenario_file,
        scenario_text=args.scenario_text,
        vx_speeds=vx_speeds,
        vy_speeds=vy_speeds,
        duration=args.duration,
        start_time=args.start_time,
        settle=args.settle,
        workers=args.workers,
        out=args.out,
        write_model=args.write_model,
        command_line=shlex.join(["python", "apps/identify_heuristics.py", *argv]),
    )
    return 0
