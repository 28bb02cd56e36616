"""Baseline (MIT's controller) vs modified (the paper's changes and ours): the runs behind
the paper's figure analogues and their metrics table (apps/compare.py)."""

import dataclasses
from pathlib import Path

import numpy as np

LOG_PERIOD = 0.002
"""Period of the runs' signal logs [s]."""


@dataclasses.dataclass(frozen=True)
class ComparisonRun:
    """One run of the comparison: a named scenario with YAML merged over it."""

    name: str
    """The run's name (its files are runs/<name>.json and .npz)."""
    scenario: str
    """The named scenario."""
    scenario_text: str
    """YAML merged over the scenario."""
    label: str
    """The run's label in the figures."""


_VELOCITY_STEPS = (
    "{command: !VelocitySchedule {points: [[1.5, 0.2, 0, 0], [4.0, 0.5, 0, 0], [6.5, 0.8, 0, 0]]}, "
)
_PLATFORM = (
    "{terrain: !Step {height: 0.06, x: 0.55, depth: 2.0, width: 2.0}, "
    "command: !ConstantVelocity {vx: 0.3, start_time: 1.0}, "
)

COMPARISON_RUNS = (
    ComparisonRun(
        "stairs_baseline", "stairs_blind_15cm", "{controller: {baseline: true}}", "baseline"
    ),
    ComparisonRun("stairs_modified", "stairs_blind_15cm", "", "modified"),
    ComparisonRun(
        "heuristics_off",
        "trot_flat",
        _VELOCITY_STEPS + "controller: {wbic: false, pitch_roll_heuristics: false}, duration: 9.0}",
        "heuristics off",
    ),
    ComparisonRun(
        "heuristics_on",
        "trot_flat",
        _VELOCITY_STEPS + "controller: {wbic: false, pitch_roll_heuristics: true, "
        "heuristics_file: models/a1/heuristics_leg_controller.yaml}, duration: 9.0}",
        "heuristics on",
    ),
    ComparisonRun(
        "obstacle_baseline",
        "trot_flat",
        _PLATFORM + "controller: {baseline: true, swing: {height: 0.10}}, duration: 5.0}",
        "baseline",
    ),
    ComparisonRun(
        "obstacle_modified",
        "trot_flat",
        _PLATFORM + "controller: {early_contact: true, swing: {height: 0.10}}, duration: 5.0}",
        "modified",
    ),
    ComparisonRun("balance_baseline", "balance_step", "{controller: {baseline: true}}", "baseline"),
    ComparisonRun("balance_modified", "balance_step", "", "modified"),
)
"""The runs, in the order of the metrics table: stairs (Fig. 4), heuristics (Fig. 5),
obstacle (Fig. 6), balance (Fig. 8, 9)."""


def comparison_run(name: str) -> ComparisonRun:
    """The ComparisonRun of that name."""
    return next(run for run in COMPARISON_RUNS if run.name == name)


def run_one(task: tuple) -> tuple[str, dict]:
    """Worker: one run (task: name, scenario, scenario text, output folder, seed), writing
    its report and logs to <folder>/runs/; returns (name, report)."""
    from quad_drake.scenario import load_scenario
    from quad_drake.simulation.runner import RunOptions, run_scenario

    name, scenario_name, text, out, seed = task
    scenario = load_scenario(scenario_name=scenario_name, scenario_text=text)
    scenario.seed = seed
    runs = Path(out) / "runs"
    report = run_scenario(
        scenario,
        scenario_name,
        RunOptions(
            report_path=runs / f"{name}.json", logs_path=runs / f"{name}.npz", log_period=LOG_PERIOD
        ),
    )
    return name, report


def joint_torques(logs: dict, scenario_name: str, scenario_text: str) -> np.ndarray:
    """The actuation log [N m] reordered to project joint order (FR, FL, RR, RL x hip,
    thigh, calf)."""
    from quad_drake.scenario import load_scenario
    from quad_drake.simulation.diagram_builder import make_diagram

    sim = make_diagram(load_scenario(scenario_name=scenario_name, scenario_text=scenario_text))
    return logs["actuation"][:, sim.index_maps.actuator_from_project]


def metrics_row(name: str, report: dict, torques: np.ndarray) -> dict:
    """One run's metrics: outcome, attitude and height errors (rad, m), peak torques (N m)
    and distance (m)."""
    hips = np.abs(torques[:, 0::3]) if torques.size else np.zeros((1, 4))
    return {
        "run": name,
        "fell": report["fell"],
        "fall_reason": report["fall_reason"],
        "success": report["success"],
        "steps_climbed": report["steps_climbed"],
        "pitch_rms_error_rad": report["pitch_rms_error_rad"],
        "roll_rms_error_rad": report["roll_rms_error_rad"],
        "com_height_rms_error_m": report["base_height_rms_error_m"],
        "height_above_terrain_rms_error_m": report["base_height_above_terrain_rms_error_m"],
        "peak_hip_torque_nm": float(hips.max()),
        "peak_fr_torque_nm": float(np.abs(torques[:, 0:3]).max()) if torques.size else 0.0,
        "distance_m": report["distance_travelled_m"],
    }


def format_value(value: float | None, scale: float = 1.0, digits: int = 3) -> str:
    """value * scale with `digits` decimals; "-" for None."""
    return "-" if value is None else f"{value * scale:.{digits}f}"


def metrics_markdown(rows: list[dict]) -> str:
    """The metrics rows as a Markdown table (heights in cm)."""
    lines = [
        "| run | fell | success | steps | pitch rms (rad) | roll rms (rad) | "
        "COM height rms vs reference (cm) | base height above terrain rms (cm) | "
        "peak hip torque (N m) | peak FR torque (N m) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['run']} | {'yes: ' + row['fall_reason'] if row['fell'] else 'no'} | "
            f"{'yes' if row['success'] else 'no'} | {row['steps_climbed']} | "
            f"{format_value(row['pitch_rms_error_rad'])} | "
            f"{format_value(row['roll_rms_error_rad'])} | "
            f"{format_value(row['com_height_rms_error_m'], 100, 1)} | "
            f"{format_value(row['height_above_terrain_rms_error_m'], 100, 1)} | "
            f"{row['peak_hip_torque_nm']:.1f} | {row['peak_fr_torque_nm']:.1f} |"
        )
    return "\n".join(lines) + "\n"
