"""Identifies the pitch/roll velocity heuristics (paper section 3.3) on flat ground.

    python apps/identify_heuristics.py [--scenario trot_flat] [--scenario-text YAML]
        [--vx 0.0,0.2,0.4,0.6,0.8] [--vy -0.3,-0.15,0.0,0.15,0.3] [--duration 6]
        [--settle 2] [--workers N] [--out models/<robot>/heuristics.yaml]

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

Writes FILE (default models/<robot>/heuristics.yaml, which the controller loads when
controller.pitch_roll_heuristics is on: {k_vx, k_ox, k_vy, k_oy}; comments give R^2, the
speeds, the scenario, the robot and the command) and FILE's stem + .samples.json (every
run's numbers).
"""

import argparse
import dataclasses
import json
import math
import multiprocessing
import os
import shlex
import sys
import time
from pathlib import Path

import numpy as np

DEFAULT_VX = "0.0,0.2,0.4,0.6,0.8"
DEFAULT_VY = "-0.3,-0.15,0.0,0.15,0.3"
PAPER = {"k_vx": 0.072, "k_ox": 0.047, "k_vy": -0.33, "k_oy": 0.00027}
# The speed limits ConstantVelocity.validate accepts.
MAX_SPEED = {"--vx": 3.0, "--vy": 2.0}


# ----------------------------------------------------------------------------- fitting


def fit_line(x, y):
    """Least-squares y = slope * x + intercept; returns (slope, intercept, r_squared).

    r_squared = 1 - SS_res / SS_tot (nan when y is constant and the fit is not exact, 1.0
    when it is). Raises ValueError for fewer than two distinct x or non-finite data."""
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError(f"x and y differ in length ({x.size} vs {y.size})")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y must be finite")
    if np.unique(x).size < 2:
        raise ValueError("a line needs at least two distinct x values")
    design = np.stack([x, np.ones_like(x)], axis=1)
    (slope, intercept), *_ = np.linalg.lstsq(design, y, rcond=None)
    residual = y - (slope * x + intercept)
    ss_res = float(residual @ residual)
    ss_tot = float(((y - y.mean()) ** 2).sum())
    if ss_tot > 0.0:
        r_squared = 1.0 - ss_res / ss_tot
    else:
        r_squared = 1.0 if ss_res <= 1e-30 else math.nan
    return float(slope), float(intercept), float(r_squared)


# Which angle each experiment fits, and the coefficient names.
_EXPERIMENTS = {
    "x": {"speed": "vx", "angle": "pitch", "slope": "k_vx", "intercept": "k_ox"},
    "y": {"speed": "vy", "angle": "roll", "slope": "k_vy", "intercept": "k_oy"},
}


def identify(samples) -> dict:
    """Fits the heuristics to run samples.

    samples: dicts with at least axis ("x" | "y"), speed [m/s] (the desired speed along that
    axis), pitch and roll [rad] (mean measured angles, Drake convention) and fell (bool; a
    sample that fell, or has a non-finite angle, is not used).

    Returns {"heuristics": {k_vx, k_ox, k_vy, k_oy} (the correction: the negated fit; only
    those identified),
    "x": {...}, "y": {...}} where each experiment is {identified, speeds, angles, slope,
    intercept, r_squared, skipped (speeds that fell), reason (when not identified)}."""
    result = {"heuristics": {}}
    for axis, names in _EXPERIMENTS.items():
        mine = [s for s in samples if s["axis"] == axis]
        used = [s for s in mine
                if not s.get("fell", False) and math.isfinite(s[names["angle"]])]
        used.sort(key=lambda s: s["speed"])
        entry = {"angle": names["angle"], "speeds": [s["speed"] for s in used],
                 "angles": [s[names["angle"]] for s in used],
                 "skipped": sorted(s["speed"] for s in mine if s not in used),
                 "identified": False, "slope": None, "intercept": None, "r_squared": None}
        if len({s["speed"] for s in used}) < 2:
            entry["reason"] = (f"{len(used)} usable {names['speed']} run(s); a line needs "
                               "two distinct speeds")
        else:
            slope, intercept, r_squared = fit_line(entry["speeds"], entry["angles"])
            entry.update(identified=True, slope=slope, intercept=intercept,
                         r_squared=r_squared)
            # The correction cancels the drift (module docstring: sign).
            result["heuristics"][names["slope"]] = -slope
            result["heuristics"][names["intercept"]] = -intercept
        result[axis] = entry
    return result


# ------------------------------------------------------------------------- one run (worker)


def _run_task(task: dict) -> dict:
    """One scenario run at one (vx, vy); the mean measured attitude over the settled
    window. task: scenario_yaml (dump_typed of the Scenario, already configured), vx, vy,
    measure_from [s]. Runs in a pool worker (Drake objects do not pickle, so the scenario
    travels as YAML)."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RollPitchYaw, RotationMatrix

    from quad_drake.common.config_loading import load_typed
    from quad_drake.common.timing import reset_timing
    from quad_drake.scenario import Scenario, make_diagram
    from quad_drake.simulation.runner import prepare_simulator

    wall_start = time.perf_counter()
    reset_timing()
    scenario = load_typed(schema=Scenario, data=task["scenario_yaml"])
    sim = make_diagram(scenario)
    simulator = prepare_simulator(scenario, sim)
    context = simulator.get_mutable_context()
    monitor_context = sim.fall_monitor.GetMyContextFromRoot(context)
    simulator.Initialize()
    while context.get_time() < scenario.duration - 1e-9:
        simulator.AdvanceTo(min(context.get_time() + 0.25, scenario.duration))
        if scenario.stop_on_fall and sim.fall_monitor.fall_record_output.Eval(
                monitor_context).fell:
            break
    record = sim.fall_monitor.fall_record_output.Eval(monitor_context)

    log = sim.state_logger.FindLog(context)
    times, states = log.sample_times(), log.data()
    index_maps = sim.index_maps
    window = times >= task["measure_from"] - 1e-9
    rpy, v_yaw = [], []
    start_v = index_maps.drake_v_base
    for k in np.flatnonzero(window):
        wxyz, _ = index_maps.base_pose(states[: index_maps.nq, k])
        angles = RollPitchYaw(RotationMatrix(Quaternion(wxyz / np.linalg.norm(wxyz))))
        rpy.append(angles.vector())
        v_W = states[index_maps.nq + start_v + 3: index_maps.nq + start_v + 5, k]
        c, s = math.cos(angles.yaw_angle()), math.sin(angles.yaw_angle())
        v_yaw.append([c * v_W[0] + s * v_W[1], -s * v_W[0] + c * v_W[1]])
    rpy, v_yaw = np.array(rpy).reshape(-1, 3), np.array(v_yaw).reshape(-1, 2)

    reference_pitch = reference_roll = math.nan
    if "reference_trajectory" in sim.loggers:
        ref_log = sim.loggers["reference_trajectory"].FindLog(context)
        ref_window = ref_log.sample_times() >= task["measure_from"] - 1e-9
        if ref_window.any():
            reference_roll = float(ref_log.data()[0, ref_window].mean())
            reference_pitch = float(ref_log.data()[1, ref_window].mean())

    def mean(values):
        return float(np.mean(values)) if len(values) else math.nan

    def std(values):
        return float(np.std(values)) if len(values) else math.nan

    fell = bool(record.fell)
    return {
        "vx": task["vx"], "vy": task["vy"], "fell": fell,
        "fall_reason": record.reason if fell else None,
        "fall_time_s": float(record.time) if fell else None,
        "sim_time_s": float(context.get_time()),
        "n": int(len(rpy)),
        "pitch": mean(rpy[:, 1]), "roll": mean(rpy[:, 0]),
        "pitch_std": std(rpy[:, 1]), "roll_std": std(rpy[:, 0]),
        "reference_pitch": reference_pitch, "reference_roll": reference_roll,
        "measured_vx": mean(v_yaw[:, 0]), "measured_vy": mean(v_yaw[:, 1]),
        "wall_time_s": time.perf_counter() - wall_start,
    }


# ------------------------------------------------------------------------------- the app


def _speeds(text: str, flag: str):
    """Parses a comma list of speeds (empty: that experiment is skipped)."""
    from quad_drake.cli import fail, number_list

    limit = MAX_SPEED[flag]
    values = number_list(text, flag=flag, example="0,0.2,0.4",
                         in_range=lambda value: abs(value) <= limit,
                         range_text=f"[-{limit}, {limit}] m/s")
    if len(values) == 1:
        fail(f"{flag}: one speed ({values[0]}) cannot give a line; give two or more, "
             "or '' to skip this experiment")
    return values


def _configured(scenario, *, vx, vy, start_time, duration):
    """The scenario with the command replaced and the reference level, heuristics off."""
    from quad_drake.planning.commands import ConstantVelocity

    controller = dataclasses.replace(scenario.controller, pitch_roll_heuristics=False,
                                     walking_plane=False)
    return dataclasses.replace(
        scenario, controller=controller, duration=duration,
        command=ConstantVelocity(vx=vx, vy=vy, wz=0.0, start_time=start_time))


def _fmt(value, digits=4):
    return "n/a" if value is None or (isinstance(value, float) and not math.isfinite(value)) \
        else f"{value:+.{digits}f}"


def _print_table(runs, vx_speeds, vy_speeds):
    print(f"{'experiment':<10} {'speed [m/s]':>11} {'mean angle [rad]':>17} {'std':>7} "
          f"{'ref':>8} {'measured v':>10} {'n':>5}  status")
    for axis, speeds, key, angle, measured in (("x", vx_speeds, "vx", "pitch", "measured_vx"),
                                               ("y", vy_speeds, "vy", "roll", "measured_vy")):
        for speed in speeds:
            run = runs[(speed, 0.0) if axis == "x" else (0.0, speed)]
            status = (f"FELL at {run['fall_time_s']:.2f} s ({run['fall_reason']}), skipped"
                      if run["fell"] else "ok")
            print(f"{axis + ' ' + angle:<10} {speed:>11.3f} {_fmt(run[angle], 5):>17} "
                  f"{run[angle + '_std']:>7.4f} {_fmt(run['reference_' + angle], 3):>8} "
                  f"{_fmt(run[measured], 3):>10} {run['n']:>5}  {status}")


def _comparison(heuristics) -> str:
    parts = []
    for key, paper in PAPER.items():
        ours = heuristics.get(key)
        parts.append(f"{key} {'n/a' if ours is None else f'{ours:+.4f}'} (paper {paper:+g})")
    return ("correction vs the paper's printed values (A1, Raisim; see the sign note in the "
            "module docstring): " + ", ".join(parts))


def _yaml_text(*, fit, path, scenario_name, robot, vx_speeds, vy_speeds, skipped, command,
               controller_note) -> str:
    heuristics = fit["heuristics"]
    lines = [
        "# Pitch/roll velocity heuristics (paper section 3.3), identified by",
        f"#   {command}",
        f"# scenario: {scenario_name} (robot: {robot}; {controller_note}), flat ground,",
        "# heuristics and walking plane off during the runs; Drake RollPitchYaw signs",
        "# (pitch > 0 nose down, roll > 0 left side up), angles in rad, speeds in m/s.",
    ]
    for axis, speeds in (("x", vx_speeds), ("y", vy_speeds)):
        entry = fit[axis]
        names = _EXPERIMENTS[axis]
        if entry["identified"]:
            lines.append(f"# drift {names['angle']} = {entry['slope']:+.6g} * {names['speed']} "
                         f"{entry['intercept']:+.6g} (the correction is its negative): "
                         f"R^2 = {entry['r_squared']:.4f} over "
                         f"{names['speed']} = {', '.join(f'{s:g}' for s in entry['speeds'])}")
        elif speeds:
            lines.append(f"# {names['slope']}, {names['intercept']} not identified: "
                         f"{entry['reason']} (they keep the scenario's values)")
    if skipped:
        lines.append(f"# skipped (fell): {', '.join(skipped)}")
    lines.append(f"# {_comparison(heuristics)}")
    lines.append("# Loaded as controller.heuristics when controller.pitch_roll_heuristics is on")
    lines.append(f"# (controller.heuristics_file: robot = models/{robot}/heuristics.yaml, or "
                 "this file's path).")
    lines += [f"{key}: {heuristics[key]:.6g}" for key in ("k_vx", "k_ox", "k_vy", "k_oy")
              if key in heuristics]
    return "\n".join(lines) + "\n"


def run(*, scenario_name="trot_flat", scenario_file=None, scenario_text="", vx_speeds=None,
        vy_speeds=None, duration=6.0, start_time=1.5, settle=2.0, workers=None, out=None,
        command_line="python apps/identify_heuristics.py") -> dict:
    """Runs the experiments, fits, prints the table and writes FILE and its samples JSON.
    Returns {"fit": identify(...), "runs": [...], "out": Path, "samples": Path}."""
    from quad_drake.cli import fail
    from quad_drake.common.config_loading import ConfigError, dump_typed
    from quad_drake.scenario import load_scenario
    from quad_drake.terrain.terrains import Flat

    vx_speeds = [float(v) for v in (vx_speeds if vx_speeds is not None else
                                    DEFAULT_VX.split(","))]
    vy_speeds = [float(v) for v in (vy_speeds if vy_speeds is not None else
                                    DEFAULT_VY.split(","))]
    if not vx_speeds and not vy_speeds:
        fail("--vx/--vy: both empty, nothing to identify")
    if start_time < 0:
        fail(f"--start-time: must be >= 0, got {start_time}")
    if settle < 0:
        fail(f"--settle: must be >= 0, got {settle}")
    if duration <= start_time + settle:
        fail(f"--duration: {duration} s leaves no measurement window after --start-time "
             f"{start_time} + --settle {settle} s")
    if workers is not None and workers < 1:
        fail(f"--workers: must be >= 1, got {workers}")
    try:
        base = load_scenario(scenario_name=scenario_name, scenario_file=scenario_file,
                             scenario_text=scenario_text)
    except ConfigError as error:
        fail(str(error))
    if base.controller.mode != "locomotion":
        fail(f"--scenario: {scenario_name} uses controller.mode {base.controller.mode}; "
             "the identification needs the locomotion controller")
    if not isinstance(base.terrain, Flat):
        fail(f"--scenario: {scenario_name} has terrain !{type(base.terrain).__name__}; the "
             "identification is defined on !Flat ground")
    robot = base.robot.name
    from quad_drake import MODELS_DIR

    if out is None:
        out = MODELS_DIR / robot / "heuristics.yaml"
        samples_path = Path("out") / f"heuristics_{robot}.samples.json"
    else:
        out = Path(out)
        samples_path = out.with_name(out.stem + ".samples.json")

    keys = [(v, 0.0) for v in vx_speeds] + [(0.0, v) for v in vy_speeds]
    keys = list(dict.fromkeys(keys))  # (0, 0) serves both experiments
    tasks = []
    for vx, vy in keys:
        configured = _configured(base, vx=vx, vy=vy, start_time=start_time, duration=duration)
        try:
            configured.validate()
        except ConfigError as error:
            fail(str(error))
        tasks.append({"scenario_yaml": dump_typed(configured), "vx": vx, "vy": vy,
                      "measure_from": start_time + settle})
    workers = min(workers or os.cpu_count() or 1, len(tasks))
    print(f"identifying heuristics: scenario {scenario_name}, robot {robot}, "
          f"wbic {base.controller.wbic}, {len(tasks)} runs x {duration:g} s on {workers} "
          f"worker(s); measuring over [{start_time + settle:g}, {duration:g}] s", flush=True)
    wall_start = time.perf_counter()
    results = []
    if workers == 1:
        for task in tasks:
            results.append(_run_task(task))
            print(f"  done vx={task['vx']:g} vy={task['vy']:g}", flush=True)
    else:
        with multiprocessing.get_context("spawn").Pool(workers, maxtasksperchild=1) as pool:
            for result in pool.imap_unordered(_run_task, tasks):
                results.append(result)
                print(f"  done vx={result['vx']:g} vy={result['vy']:g} "
                      f"({result['wall_time_s']:.1f} s)", flush=True)
    wall_time = time.perf_counter() - wall_start
    runs = {(r["vx"], r["vy"]): r for r in results}

    samples = []
    for axis, speeds in (("x", vx_speeds), ("y", vy_speeds)):
        for speed in speeds:
            run_ = runs[(speed, 0.0) if axis == "x" else (0.0, speed)]
            samples.append({"axis": axis, "speed": speed, **run_})
    fit = identify(samples)

    print()
    _print_table(runs, vx_speeds, vy_speeds)
    print()
    for axis in ("x", "y"):
        entry, names = fit[axis], _EXPERIMENTS[axis]
        if entry["identified"]:
            print(f"drift {names['angle']} = {entry['slope']:+.5f} {names['speed']} "
                  f"{entry['intercept']:+.5f}   R^2 = {entry['r_squared']:.4f} "
                  f"({len(entry['speeds'])} speeds)  ->  correction {names['slope']} = "
                  f"{-entry['slope']:+.5f} rad s/m, {names['intercept']} = "
                  f"{-entry['intercept']:+.5f} rad")
        elif (vx_speeds if axis == "x" else vy_speeds):
            print(f"{names['slope']}, {names['intercept']}: not identified ({entry['reason']})")
    print(_comparison(fit["heuristics"]))
    skipped = [f"vx={r['vx']:g} vy={r['vy']:g}" for r in results if r["fell"]]
    if skipped:
        print(f"skipped (fell): {', '.join(skipped)}")
    from quad_drake.planning.walking_plane import PitchRollHeuristics
    try:
        PitchRollHeuristics(**fit["heuristics"]).validate()
    except ValueError as error:
        print(f"warning: the fitted values would not load as controller.heuristics ({error})")

    controller_note = ("WBIC" if base.controller.wbic else "leg controller (no WBIC)") + \
        f", estimator {base.controller.estimator}"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(_yaml_text(fit=fit, path=out, scenario_name=scenario_name, robot=robot,
                              vx_speeds=vx_speeds, vy_speeds=vy_speeds, skipped=skipped,
                              command=command_line, controller_note=controller_note))
    samples_path.parent.mkdir(parents=True, exist_ok=True)
    samples_path.write_text(json.dumps(_json_clean({
        "command": command_line, "scenario": scenario_name, "scenario_text": scenario_text,
        "robot": robot, "wbic": base.controller.wbic, "duration_s": duration,
        "start_time_s": start_time, "measure_from_s": start_time + settle,
        "wall_time_s": wall_time, "fit": fit, "samples": samples}), indent=2) + "\n")
    print(f"wrote {out} and {samples_path} ({wall_time:.0f} s wall)")
    return {"fit": fit, "runs": results, "out": out, "samples": samples_path}


def _json_clean(value):
    if isinstance(value, dict):
        return {key: _json_clean(item) for key, item in value.items()}
    if isinstance(value, list):
        return [_json_clean(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _join_negative_lists(argv):
    """'--vy -0.3,0.3' as '--vy=-0.3,0.3' (argparse would read -0.3,0.3 as an option)."""
    joined, index = [], 0
    while index < len(argv):
        item = argv[index]
        following = argv[index + 1] if index + 1 < len(argv) else ""
        if item in ("--vx", "--vy") and following.startswith("-") and \
                following[1:2] in tuple("0123456789."):
            joined.append(f"{item}={following}")
            index += 2
            continue
        joined.append(item)
        index += 1
    return joined


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="trot_flat",
                        help="scenario whose robot and controller are identified (its "
                             "command is replaced; default trot_flat)")
    parser.add_argument("--scenario-file", type=Path, default=None,
                        help="YAML file of named scenarios (default: apps/scenarios.yaml)")
    parser.add_argument("--scenario-text", default="",
                        help="YAML merged over the scenario, e.g. 'controller: {wbic: false}'")
    parser.add_argument("--vx", default=DEFAULT_VX,
                        help=f"X experiment speeds [m/s], comma list ('' skips; default "
                             f"{DEFAULT_VX})")
    parser.add_argument("--vy", default=DEFAULT_VY,
                        help=f"Y experiment speeds [m/s], comma list ('' skips; default "
                             f"{DEFAULT_VY})")
    parser.add_argument("--duration", type=float, default=6.0,
                        help="simulated seconds per run (default 6)")
    parser.add_argument("--start-time", type=float, default=1.5,
                        help="the command starts here [s] (default 1.5)")
    parser.add_argument("--settle", type=float, default=2.0,
                        help="measure from start time + settle [s] (default 2)")
    parser.add_argument("--workers", type=int, default=None,
                        help="parallel runs (default: os.cpu_count())")
    parser.add_argument("--out", type=Path, default=None,
                        help="YAML to write (default models/<robot>/heuristics.yaml, the "
                             "controller's default source); the "
                             "samples go next to it as <stem>.samples.json")
    args = parser.parse_args(_join_negative_lists(argv))
    vx_speeds = _speeds(args.vx, "--vx")
    vy_speeds = _speeds(args.vy, "--vy")
    run(scenario_name=args.scenario, scenario_file=args.scenario_file,
        scenario_text=args.scenario_text, vx_speeds=vx_speeds, vy_speeds=vy_speeds,
        duration=args.duration, start_time=args.start_time, settle=args.settle,
        workers=args.workers, out=args.out,
        command_line=shlex.join(["python", "apps/identify_heuristics.py", *argv]))


if __name__ == "__main__":
    main()
