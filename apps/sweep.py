"""Success rate vs step height on stairs, baseline vs the paper's modifications (F4).

    python apps/sweep.py --scenario stairs_blind_15cm --step-heights 0.10,0.15 --trials N
        --configs baseline,modified[,perceptive] [--seed S] [--workers K] [--duration S]
        [--scenario-file F] [--scenario-text YAML] --out DIR

Configurations (controller keys; a key the ControllerConfig does not have is skipped, so the
tool keeps working as keys are added):
    baseline    early_contact, walking_plane, pitch_roll_heuristics, global_height_heuristic
                all false and baseline true (MIT's convex-MPC controller as is: also none
                of our stairs additions, see ControllerConfig.resolved).
    modified    the scenario's own controller (baseline false): for stairs_blind_15cm
                early contact, walking plane, heuristics and our additions on, the global
                height heuristic off (it measured worse: README, "Stairs").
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

Duration per trial: --duration, else the scenario's when it already is a locomotion
!ConstantVelocity scenario, else 15 s (stairs at 0.2-0.4 m/s need about that).

Writes in DIR:
    results.json  {config: {step_height: {success_rate, success_rate_ci95, trials, falls,
                  successes, errors, mean_steps_climbed, fall_causes}}} (step heights as
                  strings, e.g. "0.10"; success_rate_ci95: the 95 % Wilson score interval
                  [low, high] of the rate, which at 20 trials is about +-20 points around
                  one half; fall_causes: {cause: count}, most frequent first, see
                  simulation/fall_monitor.py's fall_cause)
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
import csv
import dataclasses
import json
import math
import multiprocessing
import os
import shlex
import sys
import time
import traceback
from pathlib import Path

import numpy as np

# Paper modifications: every one false in the baseline (modified is the scenario as written).
MODIFICATION_KEYS = ("early_contact", "walking_plane", "pitch_roll_heuristics",
                     "global_height_heuristic")
CONFIGS = {
    "baseline": {**{key: False for key in MODIFICATION_KEYS}, "baseline": True},
    "modified": {"baseline": False},
    "perceptive": {"baseline": False, "perception": True},
}
# Keys a configuration cannot do without (refused when the ControllerConfig lacks them).
REQUIRED_KEYS = {"perceptive": ("perception",)}

RANGES = {"start_offset_m": 0.05, "yaw_deg": 5.0, "vx": (0.2, 0.4), "friction": (0.6, 1.0),
          "mass_fraction": 0.10}
DEFAULT_STAIRS_DURATION = 15.0
TRIAL_FIELDS = ["config", "step_height", "trial", "trial_seed", "start_dx", "start_dy",
                "yaw_offset_deg", "vx", "friction", "mass_factor", "mass_applied"]
OUTCOME_FIELDS = ["success", "fell", "fall_reason", "steps_climbed", "sim_time", "wall_time",
                  "error"]


# ------------------------------------------------------------------------------ the plan


def trial_plan(*, seed: int, trials: int, step_heights, configs) -> list:
    """Every trial of the sweep, in order (config, height, trial).

    The random draws depend only on (seed, step height, trial index), not on the config:
    trial k at height h is the same start, heading, command and friction for every config.
    Returns dicts with TRIAL_FIELDS (mass_applied: the factor is the plant_mass_scale)."""
    rows = []
    for config in configs:
        for height in step_heights:
            for trial in range(int(trials)):
                sequence = np.random.SeedSequence(
                    int(seed), spawn_key=(int(round(float(height) * 1e4)), trial))
                rng = np.random.default_rng(sequence)
                offset, yaw = RANGES["start_offset_m"], RANGES["yaw_deg"]
                rows.append({
                    "config": config, "step_height": float(height), "trial": trial,
                    "trial_seed": int(rng.integers(0, 2**31 - 1)),
                    "start_dx": float(rng.uniform(-offset, offset)),
                    "start_dy": float(rng.uniform(-offset, offset)),
                    "yaw_offset_deg": float(rng.uniform(-yaw, yaw)),
                    "vx": float(rng.uniform(*RANGES["vx"])),
                    "friction": float(rng.uniform(*RANGES["friction"])),
                    "mass_factor": float(1.0 + rng.uniform(-RANGES["mass_fraction"],
                                                           RANGES["mass_fraction"])),
                    "mass_applied": True,
                })
    return rows


def controller_keys(config: str, controller) -> dict:
    """{key: value} of the config that the given ControllerConfig has (others skipped)."""
    names = {field.name for field in dataclasses.fields(controller)}
    return {key: value for key, value in CONFIGS[config].items() if key in names}


def prepare_base(scenario, *, duration=None):
    """The sweep's base scenario: locomotion controller, a !ConstantVelocity command,
    stop_on_fall, the duration (see the module doc). Pure; returns a new Scenario."""
    from quad_drake.planning.commands import ConstantVelocity

    forced_locomotion = scenario.controller.mode != "locomotion"
    command = scenario.command
    if not isinstance(command, ConstantVelocity):
        command = ConstantVelocity(vx=0.3, vy=0.0, wz=0.0, start_time=1.0)
    else:
        command = dataclasses.replace(command, vy=0.0, wz=0.0)
    if duration is None:
        duration = (scenario.duration if not forced_locomotion
                    and isinstance(scenario.command, ConstantVelocity)
                    else DEFAULT_STAIRS_DURATION)
    controller = dataclasses.replace(scenario.controller, mode="locomotion")
    return dataclasses.replace(scenario, controller=controller, command=command,
                               duration=float(duration), stop_on_fall=True)


def trial_scenario(row: dict, base):
    """The Scenario of one trial (row from trial_plan) over a prepared base Scenario."""
    base = prepare_base(base, duration=base.duration)
    controller = dataclasses.replace(base.controller,
                                     **controller_keys(row["config"], base.controller))
    terrain = dataclasses.replace(base.terrain, step_height=float(row["step_height"]),
                                  step_heights=[])
    initial = dataclasses.replace(
        base.initial_state, x=base.initial_state.x + row["start_dx"],
        y=base.initial_state.y + row["start_dy"],
        yaw_deg=base.initial_state.yaw_deg + row["yaw_offset_deg"])
    command = dataclasses.replace(base.command, vx=float(row["vx"]), vy=0.0, wz=0.0)
    return dataclasses.replace(base, controller=controller, terrain=terrain,
                               initial_state=initial, command=command,
                               friction=float(row["friction"]), seed=int(row["trial_seed"]),
                               plant_mass_scale=float(row["mass_factor"]))


def trial_scenario_text(row: dict, base_yaml: str) -> str:
    """The YAML (dump_typed) of one trial's Scenario; base_yaml is dump_typed of the base
    Scenario (prepared or not). Loadable with load_typed, or as --scenario-text."""
    from quad_drake.common.config_loading import dump_typed, load_typed
    from quad_drake.scenario import Scenario

    base = load_typed(schema=Scenario, data=base_yaml)
    return dump_typed(trial_scenario(row, base))


# ---------------------------------------------------------------------------- the worker


def run_trial(task: dict) -> dict:
    """Runs one trial. task: {row, scenario_yaml, name}. Returns the row plus
    {success, fell, fall_reason, steps_climbed, sim_time, wall_time, error}; an exception
    is caught and reported in error (the trial then counts as an error, not a fall)."""
    wall_start = time.perf_counter()
    outcome = {"success": False, "fell": False, "fall_reason": None, "steps_climbed": 0,
               "sim_time": 0.0, "wall_time": 0.0, "error": None}
    try:
        from quad_drake.common.config_loading import load_typed
        from quad_drake.scenario import Scenario
        from quad_drake.simulation.runner import RunOptions, run_scenario

        scenario = load_typed(schema=Scenario, data=task["scenario_yaml"])
        report = run_scenario(scenario, task["name"], RunOptions())
        outcome.update(success=bool(report["success"]), fell=bool(report["fell"]),
                       fall_reason=report.get("fall_reason"),
                       steps_climbed=int(report.get("steps_climbed", 0)),
                       sim_time=float(report.get("sim_time_s", 0.0)))
    except Exception as error:  # noqa: BLE001 - reported per trial, never hidden
        outcome["error"] = f"{type(error).__name__}: {error}"
        outcome["traceback"] = traceback.format_exc()
    outcome["wall_time"] = time.perf_counter() - wall_start
    return {**task["row"], **outcome}


# ----------------------------------------------------------------------- summary, writers


def height_key(height: float) -> str:
    """'0.10' for 0.1, '0.125' for 0.125 (results.json keys)."""
    text = f"{height:.2f}"
    return text if abs(float(text) - height) < 1e-9 else f"{height:g}"


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> list:
    """[low, high]: the Wilson score interval of a binomial rate (95 % for z = 1.96). It
    stays inside [0, 1] and is not empty at 0/n or n/n, unlike the normal approximation."""
    if trials <= 0:
        return [0.0, 1.0]
    rate = successes / trials
    scale = 1.0 + z * z / trials
    centre = (rate + z * z / (2 * trials)) / scale
    half = z * math.sqrt(rate * (1.0 - rate) / trials + z * z / (4 * trials * trials)) / scale
    return [max(0.0, centre - half), min(1.0, centre + half)]


def ranked(counts: dict) -> dict:
    """counts ({name: count}) most frequent first, ties by name."""
    return dict(sorted(counts.items(), key=lambda item: (-item[1], item[0])))


def summarize(rows) -> dict:
    """{config: {height_key: {success_rate, success_rate_ci95, trials, falls, successes,
    errors, mean_steps_climbed, fall_causes}}}, in the order the rows come. success_rate =
    successes / trials (errored trials count as trials without success; see errors); None
    for no trials; success_rate_ci95 = wilson_interval; fall_causes = {fall_cause: count}
    over the falls (simulation/fall_monitor.py), ranked."""
    from quad_drake.simulation.fall_monitor import fall_cause

    summary = {}
    for row in rows:
        cell = summary.setdefault(row["config"], {}).setdefault(
            height_key(row["step_height"]),
            {"success_rate": None, "success_rate_ci95": None, "trials": 0, "falls": 0,
             "successes": 0, "errors": 0, "mean_steps_climbed": None, "fall_causes": {},
             "_steps": 0})
        cell["trials"] += 1
        cell["successes"] += bool(row.get("success"))
        cell["falls"] += bool(row.get("fell"))
        cell["errors"] += row.get("error") is not None
        cell["_steps"] += int(row.get("steps_climbed") or 0)
        if row.get("fell"):
            cause = fall_cause(row.get("fall_reason"))
            cell["fall_causes"][cause] = cell["fall_causes"].get(cause, 0) + 1
    for cells in summary.values():
        for cell in cells.values():
            cell["fall_causes"] = ranked(cell["fall_causes"])
            steps = cell.pop("_steps")
            if cell["trials"]:
                cell["success_rate"] = cell["successes"] / cell["trials"]
                cell["success_rate_ci95"] = wilson_interval(cell["successes"], cell["trials"])
                cell["mean_steps_climbed"] = steps / cell["trials"]
    return summary


def markdown_table(summary: dict) -> str:
    configs = list(summary)
    heights = sorted({h for cells in summary.values() for h in cells}, key=float)
    header = "| step height [m] | " + " | ".join(
        f"{c} success [95 % interval] (falls)" for c in configs) + " |"
    lines = [header, "|" + "---|" * (len(configs) + 1)]
    for height in heights:
        cells = []
        for config in configs:
            cell = summary[config].get(height)
            if cell is None:
                cells.append("-")
                continue
            low, high = cell["success_rate_ci95"]
            text = (f"{cell['successes']}/{cell['trials']} = {100 * cell['success_rate']:.0f} % "
                    f"[{100 * low:.0f}-{100 * high:.0f} %] ({cell['falls']} falls")
            text += f", {cell['errors']} errors)" if cell["errors"] else ")"
            cells.append(text)
        lines.append(f"| {height} | " + " | ".join(cells) + " |")
    # What fell, per config over every height: which leg or body, so that a side or a
    # leg that fails more than the others shows (README, "Stairs").
    causes = []
    for config in configs:
        counts = {}
        for cell in summary[config].values():
            for cause, count in cell["fall_causes"].items():
                counts[cause] = counts.get(cause, 0) + count
        if counts:
            causes.append(f"Falls by cause, {config}: " + ", ".join(
                f"{cause} {count}" for cause, count in ranked(counts).items()) + ".")
    if causes:
        lines += [""] + causes
    return "\n".join(lines) + "\n"


def write_scenario_next_to(path: Path, base, name: str):
    from quad_drake.scenario import dump_scenario

    path.with_name(path.stem + ".scenario.yaml").write_text(dump_scenario(base, name))


def trial_file_name(row: dict) -> str:
    """The file name of one trial's resolved scenario in DIR/trials/."""
    return (f"{row['config']}_h{height_key(float(row['step_height']))}_t{int(row['trial']):02d}"
            ".scenario.yaml")


def write_trial_scenarios(out: Path, tasks) -> Path:
    """Writes each task's scenario (under the name `trial`) to out/trials/; returns it."""
    from quad_drake.scenario import named_scenario_yaml

    folder = out / "trials"
    folder.mkdir(parents=True, exist_ok=True)
    for task in tasks:
        (folder / trial_file_name(task["row"])).write_text(
            named_scenario_yaml("trial", task["scenario_yaml"]))
    return folder


def write_outputs(out: Path, rows, summary, *, base, name, header_lines) -> dict:
    """Writes results.json, trials.csv, table.md, success_rate.png (+ .scenario.yaml each)."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {"results": out / "results.json", "csv": out / "trials.csv",
             "table": out / "table.md", "plot": out / "success_rate.png"}
    paths["results"].write_text(json.dumps(summary, indent=2) + "\n")
    with open(paths["csv"], "w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=TRIAL_FIELDS + OUTCOME_FIELDS,
                                extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow(row)
    paths["table"].write_text("\n".join(f"{line}  " for line in header_lines) + "\n\n"
                              + markdown_table(summary))
    write_plot(paths["plot"], summary, title=f"{name}")
    for path in paths.values():
        write_scenario_next_to(path, base, name)
    return paths


def write_plot(path: Path, summary: dict, *, title: str):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(6.0, 4.0))
    styles = [("-", "o", 9), ("--", "s", 6), (":", "^", 5)]
    for index, (config, cells) in enumerate(summary.items()):
        heights = sorted(cells, key=float)
        line, marker, size = styles[index % len(styles)]
        # Distinct styles so equal curves stay visible on top of each other.
        rates = np.array([cells[h]["success_rate"] for h in heights], dtype=float)
        intervals = np.array([cells[h]["success_rate_ci95"] for h in heights], dtype=float)
        # The bars are the 95 % Wilson intervals: how far the rate may be from the measured.
        axes.errorbar([float(h) for h in heights], rates,
                      yerr=[rates - intervals[:, 0], intervals[:, 1] - rates], capsize=3,
                      linestyle=line, marker=marker, markersize=size, label=f"{config}")
    trials = sorted({cell["trials"] for cells in summary.values() for cell in cells.values()})
    axes.set_xlabel("step height [m]")
    axes.set_ylabel("success rate")
    axes.set_ylim(-0.05, 1.05)
    axes.grid(True, alpha=0.3)
    axes.legend()
    axes.set_title(f"{title}: {'/'.join(map(str, trials))} trials per point, 95 % intervals",
                   fontsize=9)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


# ------------------------------------------------------------------------------- the app


def parse_heights(text: str) -> list:
    from quad_drake.cli import fail, number_list

    heights = number_list(text, flag="--step-heights", example="0.10,0.15",
                          in_range=lambda value: 0.0 < value <= 0.5, range_text="(0, 0.5] m")
    if not heights:
        fail("--step-heights: empty (expected a comma list, e.g. 0.10,0.15)")
    return heights


def parse_configs(text: str) -> list:
    from quad_drake.cli import fail

    configs = []
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        if item not in CONFIGS:
            fail(f"--configs: unknown configuration '{item}' (known: {', '.join(CONFIGS)})")
        if item not in configs:
            configs.append(item)
    if not configs:
        fail(f"--configs: empty (choose from {', '.join(CONFIGS)})")
    return configs


def run(*, scenario_name, scenario_file=None, scenario_text="", step_heights, trials, configs,
        seed=None, workers=None, duration=None, out, command_line="python apps/sweep.py"):
    """Plans, runs, summarizes, prints and writes the sweep. Returns
    {"rows", "summary", "paths", "wall_time"}."""
    from quad_drake.cli import fail
    from quad_drake.common.config_loading import ConfigError, dump_typed
    from quad_drake.scenario import load_scenario
    from quad_drake.terrain.terrains import Stairs

    if trials < 1:
        fail(f"--trials: must be >= 1, got {trials}")
    if workers is not None and workers < 1:
        fail(f"--workers: must be >= 1, got {workers}")
    if duration is not None and not duration > 0:
        fail(f"--duration: must be > 0, got {duration}")
    try:
        loaded = load_scenario(scenario_name=scenario_name, scenario_file=scenario_file,
                               scenario_text=scenario_text)
    except ConfigError as error:
        fail(str(error))
    if not isinstance(loaded.terrain, Stairs):
        fail(f"--scenario: {scenario_name} has terrain !{type(loaded.terrain).__name__}; the "
             "sweep varies the step height of !Stairs")
    for config in configs:
        for key in REQUIRED_KEYS.get(config, ()):
            if key not in controller_keys(config, loaded.controller):
                fail(f"--configs: {config} needs controller.{key}, which ControllerConfig "
                     "does not have yet")
        try:
            dataclasses.replace(loaded.controller,
                                **controller_keys(config, loaded.controller)).validate()
        except ValueError as error:
            fail(f"--configs: {config}: {error}")
    seed = loaded.seed if seed is None else int(seed)
    base = prepare_base(loaded, duration=duration)
    base_yaml = dump_typed(base)
    rows = trial_plan(seed=seed, trials=trials, step_heights=step_heights, configs=configs)
    tasks = []
    for row in rows:
        text = trial_scenario_text(row, base_yaml)
        try:
            from quad_drake.common.config_loading import load_typed
            from quad_drake.scenario import Scenario
            load_typed(schema=Scenario, data=text).validate()
        except ConfigError as error:
            fail(f"--step-heights: {row['step_height']} gives an invalid scenario ({error})")
        tasks.append({"row": row, "scenario_yaml": text,
                      "name": f"{scenario_name}/{row['config']}/h{row['step_height']:g}"
                              f"/t{row['trial']}"})
    write_trial_scenarios(Path(out), tasks)
    workers = min(workers or os.cpu_count() or 1, len(tasks))
    skipped = sorted({key for config in configs for key in CONFIGS[config]
                      if key not in controller_keys(config, base.controller)})
    print(f"sweep: scenario {scenario_name} (robot {base.robot.name}), configs "
          f"{','.join(configs)}, heights {','.join(height_key(h) for h in step_heights)}, "
          f"{trials} trial(s) each = {len(tasks)} runs x {base.duration:g} s on {workers} "
          f"worker(s), seed {seed}", flush=True)
    if skipped:
        print(f"note: controller key(s) not in ControllerConfig yet, not set: "
              f"{', '.join(skipped)}", flush=True)

    wall_start = time.perf_counter()
    results = []

    def progress(result):
        status = ("ERROR " + result["error"] if result["error"] else
                  "success" if result["success"] else
                  f"fell ({result['fall_reason']})" if result["fell"] else "no goal")
        print(f"  [{len(results)}/{len(tasks)}] {result['config']} h={result['step_height']:g} "
              f"trial {result['trial']}: {status}, {result['steps_climbed']} steps, "
              f"{result['sim_time']:.1f} s sim in {result['wall_time']:.1f} s", flush=True)

    if workers == 1:
        for task in tasks:
            results.append(run_trial(task))
            progress(results[-1])
    else:
        with multiprocessing.get_context("spawn").Pool(workers) as pool:
            for result in pool.imap_unordered(run_trial, tasks, chunksize=1):
                results.append(result)
                progress(result)
    wall_time = time.perf_counter() - wall_start
    order = {(r["config"], r["step_height"], r["trial"]): i for i, r in enumerate(rows)}
    results.sort(key=lambda r: order[(r["config"], r["step_height"], r["trial"])])
    summary = summarize(results)
    header = [f"Sweep: `{command_line}`",
              f"scenario {scenario_name}, robot {base.robot.name}, seed {seed}, "
              f"{base.duration:g} s per trial, wall {wall_time:.0f} s on {workers} worker(s).",
              "Randomised per trial (paired across configs): start +-5 cm, yaw +-5 deg, "
              "vx 0.2-0.4 m/s, friction 0.6-1.0, plant mass +-10 %."]
    table = markdown_table(summary)
    print()
    print(table, end="")
    paths = write_outputs(Path(out), results, summary, base=base, name=scenario_name,
                          header_lines=header)
    errors = [r for r in results if r["error"]]
    for r in errors:
        print(f"trial error ({r['config']} h={r['step_height']:g} t{r['trial']}):\n"
              f"{r.get('traceback', r['error'])}", file=sys.stderr)
    print(f"wrote {', '.join(str(p) for p in paths.values())} "
          f"({wall_time:.0f} s wall)")
    return {"rows": results, "summary": summary, "paths": paths, "wall_time": wall_time,
            "errors": len(errors)}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="stairs_blind_15cm",
                        help="a !Stairs scenario (default stairs_blind_15cm)")
    parser.add_argument("--scenario-file", type=Path, default=None,
                        help="YAML file of named scenarios (default: apps/scenarios.yaml)")
    parser.add_argument("--scenario-text", default="",
                        help="YAML merged over the scenario, e.g. 'robot: {name: go1}'")
    parser.add_argument("--step-heights", default="0.05,0.10,0.15,0.18",
                        help="comma list of rises [m] (default 0.05,0.10,0.15,0.18)")
    parser.add_argument("--trials", type=int, default=5, help="trials per config and height")
    parser.add_argument("--configs", default="baseline,modified",
                        help=f"comma list from {', '.join(CONFIGS)} (default baseline,modified)")
    parser.add_argument("--seed", type=int, default=None,
                        help="plan seed (default: the scenario's seed)")
    parser.add_argument("--workers", type=int, default=None,
                        help="parallel processes (default: os.cpu_count())")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated seconds per trial (default: see the module doc; 15 "
                             "for a scenario not already a locomotion scenario)")
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    args = parser.parse_args(argv)
    heights = parse_heights(args.step_heights)
    configs = parse_configs(args.configs)
    result = run(scenario_name=args.scenario, scenario_file=args.scenario_file,
                 scenario_text=args.scenario_text, step_heights=heights, trials=args.trials,
                 configs=configs, seed=args.seed, workers=args.workers,
                 duration=args.duration, out=args.out,
                 command_line=shlex.join(["python", "apps/sweep.py", *argv]))
    if result["errors"]:
        print(f"error: {result['errors']} trial(s) raised (see above)", file=sys.stderr)
        raise SystemExit(1)


if __name__ == "__main__":
    main()
