"""Success rate vs step height on stairs, baseline vs the paper's modifications (F4).

    python apps/sweep.py --scenario stairs_blind_15cm --step-heights 0.10,0.15 --trials N
        --configs baseline,modified[,perceptive] [--seed S] [--workers K] [--duration S]
        [--irregular] [--mcap] [--backend pool|ray [--address auto|HOST:PORT]]
        [--scenario-file F] [--scenario-text YAML] --out DIR

Configurations (controller keys; a key the ControllerConfig does not have is skipped, so the
tool keeps working as keys are added):
    baseline    early_contact, walking_plane, pitch_roll_heuristics, global_height_heuristic
                all false and baseline true (MIT's convex-MPC controller as is: also none
                of our stairs additions, see ControllerConfig.resolved).
    modified    the scenario's own controller (baseline false): for stairs_blind_15cm
                early contact, walking plane, heuristics and our additions on, the global
                height heuristic off (it measured worse: docs/stairs.md).
    perceptive  modified plus perception true (refused, exit 2, where the ControllerConfig
                has no controller.perception). The perceptive scenarios
                (stairs_perceptive_15cm, _18cm) already have it: their modified is this.
Every trial forces controller.mode locomotion, a !ConstantVelocity command (vy = wz = 0,
from the scenario's command start_time when it is one, else 1.0 s), stop_on_fall true, and
the terrain's rise to the trial's step height (step_heights cleared: a regular flight).

Randomisation, per (step height, trial index), drawn from numpy's Generator seeded by
SeedSequence(seed, spawn_key=(round(height * 1e4), trial)): so the draws are the same for
every configuration (a paired comparison) and do not depend on which other heights or how
many configurations are in the run. Same seed, same plan, same results.
    start offset  initial_state.x, .y += U(-0.05, 0.05) m each
    yaw           initial_state.yaw_deg += U(-5, 5) deg (the robot's heading vs the flight)
    command       vx = U(0.2, 0.4) m/s
    friction      friction = U(0.6, 1.0)
    noise seed    seed = an integer from the same draws (IMU and foot-sensor noise)
    mass          mass_factor = U(0.9, 1.1), applied as the scenario's plant_mass_scale (the
                  simulated robot is heavier or lighter; the controller keeps the URDF's
                  mass unless it weighs itself, controller.mass).
    flight        with --irregular only, drawn after the rest (the other draws stay the
                  regular plan's): each rise U(h - 0.02, h + 0.02) m and each tread
                  U(0.26, 0.32) m (the terrain's step_heights and step_depths).

Duration per trial: --duration, else the scenario's when it already is a locomotion
!ConstantVelocity scenario, else 15 s (stairs at 0.2-0.4 m/s need about that).

Writes in DIR:
    results.json  {config: {step_height: {success_rate, success_rate_ci95, trials, falls,
                  successes, errors, mean_steps_climbed, fall_causes}}} (step heights as
                  strings, e.g. "0.10"; success_rate_ci95: the 95 % Wilson score interval
                  [low, high] of the rate, which at 20 trials is about +-20 points around
                  one half; fall_causes: {cause: count}, most frequent first, see
                  monitoring/fall_monitor.py's fall_cause)
    trials.csv    one row per trial: the plan (every draw, mass_factor included) and the
                  outcome (success, fell, fall_reason, steps_climbed, sim_time, wall_time)
    table.md      the Markdown table (also printed), and the falls by cause per config
    success_rate.png  success rate vs step height, one line per configuration
and next to each, <stem>.scenario.yaml: the resolved base scenario (before the per-trial
changes; loadable with --scenario-file), and in DIR/trials/ each trial's own resolved
scenario, <config>_h<height>_t<trial>.scenario.yaml under the name `trial`: replay one with
    python apps/simulate.py --scenario trial --scenario-file DIR/trials/modified_h0.15_t07.scenario.yaml
Trials run in a 'spawn' process pool (standard library; --workers, default one per core),
one trial per task; the scenario travels as YAML text (Drake objects do not pickle).
"""

import argparse
import dataclasses
import os
import shlex
import sys
import time
from pathlib import Path

from quad_drake.analysis.process_pool import results_as_completed
from quad_drake.analysis.progress import batch_progress
from quad_drake.analysis.sweep_outputs import trial_file_name, write_outputs, write_trial_scenarios
from quad_drake.analysis.sweep_plan import (
    CONFIGURATION_NAMES,
    configuration_keys,
    controller_keys,
    height_key,
    prepare_base,
    required_keys,
    trial_plan,
    trial_scenario_text,
)
from quad_drake.analysis.sweep_summary import markdown_table, summarize
from quad_drake.analysis.sweep_trials import run_trial


def parse_heights(text: str) -> list[float]:
    """The --step-heights comma list [m] (exits 2 on bad input)."""
    from quad_drake.cli import fail, number_list

    heights = number_list(
        text,
        flag="--step-heights",
        example="0.10,0.15",
        in_range=lambda value: 0.0 < value <= 0.5,
        range_text="(0, 0.5] m",
    )
    if not heights:
        fail("--step-heights: empty (expected a comma list, e.g. 0.10,0.15)")
    return heights


def parse_configs(text: str) -> list[str]:
    """The --configs comma list, each once (exits 2 on bad input)."""
    from quad_drake.cli import fail

    configs = []
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        if item not in CONFIGURATION_NAMES:
            fail(
                f"--configs: unknown configuration '{item}' (known: "
                f"{', '.join(CONFIGURATION_NAMES)})"
            )
        if item not in configs:
            configs.append(item)
    if not configs:
        fail(f"--configs: empty (choose from {', '.join(CONFIGURATION_NAMES)})")
    return configs


def run(
    *,
    scenario_name: str,
    scenario_file: Path | None = None,
    scenario_text: str = "",
    step_heights: list[float],
    trials: int,
    configs: list[str],
    seed: int | None = None,
    workers: int | None = None,
    duration: float | None = None,
    irregular: bool = False,
    mcap: bool = False,
    backend: str = "pool",
    address: str | None = None,
    out: Path,
    command_line: str = "python apps/sweep.py",
) -> dict:
    """Plans, runs, summarizes, prints and writes the sweep (exits 2 on bad input);
    irregular: each trial's flight its own rises and treads (trial_plan); mcap: each
    trial's MCAP log in out/mcap/; backend, address: where the trials run
    (analysis/process_pool.py). Returns
    {"rows", "summary", "paths", "wall_time", "errors"} (wall_time in s)."""
    from quad_drake.cli import fail
    from quad_drake.common.config_loading import ConfigError, dump_typed, load_typed
    from quad_drake.scenario import Scenario, load_scenario
    from quad_drake.terrain.terrains import Stairs

    if trials < 1:
        fail(f"--trials: must be >= 1, got {trials}")
    if workers is not None and workers < 1:
        fail(f"--workers: must be >= 1, got {workers}")
    if duration is not None and not duration > 0:
        fail(f"--duration: must be > 0, got {duration}")
    try:
        loaded = load_scenario(
            scenario_name=scenario_name, scenario_file=scenario_file, scenario_text=scenario_text
        )
    except ConfigError as error:
        fail(str(error))
    if not isinstance(loaded.terrain, Stairs):
        fail(
            f"--scenario: {scenario_name} has terrain !{type(loaded.terrain).__name__}; the "
            "sweep varies the step height of !Stairs"
        )
    for config in configs:
        for key in required_keys(config):
            if key not in controller_keys(config, loaded.controller):
                fail(
                    f"--configs: {config} needs controller.{key}, which ControllerConfig "
                    "does not have yet"
                )
        try:
            dataclasses.replace(
                loaded.controller, **controller_keys(config, loaded.controller)
            ).validate()
        except ValueError as error:
            fail(f"--configs: {config}: {error}")
    try:
        Path(out).mkdir(parents=True, exist_ok=True)
    except OSError as error:
        fail(f"--out: {out} cannot be created ({error.strerror})")
    if not os.access(out, os.W_OK):
        fail(f"--out: {out} is not writable")
    seed = loaded.seed if seed is None else int(seed)
    base = prepare_base(loaded, duration=duration)
    base_yaml = dump_typed(base)
    rows = trial_plan(
        seed=seed,
        trials=trials,
        step_heights=step_heights,
        configs=configs,
        irregular_steps=base.terrain.num_steps if irregular else 0,
    )
    tasks = []
    for row in rows:
        text = trial_scenario_text(row, base_yaml)
        try:
            load_typed(schema=Scenario, data=text).validate()
        except ConfigError as error:
            fail(f"--step-heights: {row['step_height']} gives an invalid scenario ({error})")
        tasks.append(
            {
                "row": row,
                "scenario_yaml": text,
                "name": f"{scenario_name}/{row['config']}/h{row['step_height']:g}/t{row['trial']}",
                "mcap_path": (
                    str(
                        Path(out) / "mcap" / trial_file_name(row).replace(".scenario.yaml", ".mcap")
                    )
                    if mcap
                    else None
                ),
            }
        )
    write_trial_scenarios(Path(out), tasks)
    workers = min(workers or os.cpu_count() or 1, len(tasks))
    skipped = sorted(
        {
            key
            for config in configs
            for key in configuration_keys(config)
            if key not in controller_keys(config, base.controller)
        }
    )
    print(
        f"sweep: scenario {scenario_name} (robot {base.robot.name}), configs "
        f"{','.join(configs)}, heights {','.join(height_key(h) for h in step_heights)}, "
        f"{trials} trial(s) each = {len(tasks)} runs x {base.duration:g} s on {workers} "
        f"worker(s), seed {seed}",
        flush=True,
    )
    if skipped:
        print(
            f"note: controller key(s) not in ControllerConfig yet, not set: {', '.join(skipped)}",
            flush=True,
        )

    wall_start = time.perf_counter()
    results = []
    for result in results_as_completed(
        run_trial, tasks, workers=workers, backend=backend, address=address
    ):
        results.append(result)
        status = (
            "ERROR " + result["error"]
            if result["error"]
            else "success"
            if result["success"]
            else f"fell ({result['fall_reason']})"
            if result["fell"]
            else "no goal"
        )
        progress = batch_progress(
            done=len(results),
            total=len(tasks),
            succeeded=sum(r["success"] for r in results),
            elapsed=time.perf_counter() - wall_start,
        )
        print(
            f"  [{len(results)}/{len(tasks)}] {result['config']} h={result['step_height']:g} "
            f"trial {result['trial']}: {status}, {result['steps_climbed']} steps, "
            f"{result['sim_time']:.1f} s sim in {result['wall_time']:.1f} s | {progress}",
            flush=True,
        )
    wall_time = time.perf_counter() - wall_start
    order = {(r["config"], r["step_height"], r["trial"]): i for i, r in enumerate(rows)}
    results.sort(key=lambda r: order[(r["config"], r["step_height"], r["trial"])])
    summary = summarize(results)
    header = [
        f"Sweep: `{command_line}`",
        f"scenario {scenario_name}, robot {base.robot.name}, seed {seed}, "
        f"{base.duration:g} s per trial, wall {wall_time:.0f} s on {workers} worker(s).",
        "Randomised per trial (paired across configs): start +-5 cm, yaw +-5 deg, "
        "vx 0.2-0.4 m/s, friction 0.6-1.0, plant mass +-10 %.",
    ]
    table = markdown_table(summary)
    print()
    print(table, end="")
    paths = write_outputs(
        Path(out), results, summary, base=base, name=scenario_name, header_lines=header
    )
    errors = [r for r in results if r["error"]]
    for r in errors:
        print(
            f"trial error ({r['config']} h={r['step_height']:g} t{r['trial']}):\n"
            f"{r.get('traceback', r['error'])}",
            file=sys.stderr,
        )
    print(f"wrote {', '.join(str(p) for p in paths.values())} ({wall_time:.0f} s wall)")
    return {
        "rows": results,
        "summary": summary,
        "paths": paths,
        "wall_time": wall_time,
        "errors": len(errors),
    }


def main(argv: list[str] | None = None) -> int:
    """python apps/sweep.py (quad-sweep): 0 when every trial ran, 1 when one raised, 2 on
    bad input."""
    from quad_drake.cli import add_backend_arguments, add_scenario_selection, backend_from_arguments

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_scenario_selection(
        parser,
        default_scenario="stairs_blind_15cm",
        scenario_help="a !Stairs scenario (default stairs_blind_15cm)",
    )
    parser.add_argument(
        "--step-heights",
        default="0.05,0.10,0.15,0.18",
        help="comma list of rises [m] (default 0.05,0.10,0.15,0.18)",
    )
    parser.add_argument("--trials", type=int, default=5, help="trials per config and height")
    parser.add_argument(
        "--configs",
        default="baseline,modified",
        help=f"comma list from {', '.join(CONFIGURATION_NAMES)} (default baseline,modified)",
    )
    parser.add_argument(
        "--seed", type=int, default=None, help="plan seed (default: the scenario's seed)"
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="parallel processes (default: os.cpu_count())"
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=None,
        help="simulated seconds per trial (default: see the module doc; 15 "
        "for a scenario not already a locomotion scenario)",
    )
    parser.add_argument(
        "--irregular",
        action="store_true",
        help="each trial's flight gets its own rises (step height +- 2 cm) and treads (26-32 cm)",
    )
    parser.add_argument(
        "--mcap", action="store_true", help="write each trial's MCAP log (Foxglove) to OUT/mcap/"
    )
    add_backend_arguments(parser)
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    args = parser.parse_args(argv)
    backend, address = backend_from_arguments(args)
    heights = parse_heights(args.step_heights)
    configs = parse_configs(args.configs)
    result = run(
        scenario_name=args.scenario,
        scenario_file=args.scenario_file,
        scenario_text=args.scenario_text,
        step_heights=heights,
        trials=args.trials,
        configs=configs,
        seed=args.seed,
        workers=args.workers,
        duration=args.duration,
        irregular=args.irregular,
        mcap=args.mcap,
        backend=backend,
        address=address,
        out=args.out,
        command_line=shlex.join(["python", "apps/sweep.py", *argv]),
    )
    if result["errors"]:
        print(f"error: {result['errors']} trial(s) raised (see above)", file=sys.stderr)
        return 1
    return 0
