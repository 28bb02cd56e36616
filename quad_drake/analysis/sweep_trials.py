"""One stairs sweep trial: its closed-loop run and its outcome."""

import time
import traceback


def run_trial(task: dict) -> dict:
    """Runs one trial. task: {row, scenario_yaml, name, mcap_path (optional: where its
    MCAP log goes)}. Returns the row plus
    {success, fell, fall_reason, steps_climbed, sim_time, distance, wall_time, error} (times
    in s, the base's horizontal distance from its start in m); an
    exception is caught and reported in error, with its traceback (the trial then counts as
    an error, not a fall)."""
    wall_start = time.perf_counter()
    outcome = {
        "success": False,
        "fell": False,
        "fall_reason": None,
        "steps_climbed": 0,
        "sim_time": 0.0,
        "distance": 0.0,
        "wall_time": 0.0,
        "error": None,
    }
    try:
        from pathlib import Path

        from quad_drake.common.config_loading import load_typed
        from quad_drake.scenario import Scenario
        from quad_drake.simulation.runner import RunOptions, run_scenario

        scenario = load_typed(schema=Scenario, data=task["scenario_yaml"])
        mcap_path = task.get("mcap_path")
        report = run_scenario(
            scenario, task["name"], RunOptions(mcap_path=Path(mcap_path) if mcap_path else None)
        )
        outcome.update(
            success=bool(report["success"]),
            fell=bool(report["fell"]),
            fall_reason=report.get("fall_reason"),
            steps_climbed=int(report.get("steps_climbed", 0)),
            sim_time=float(report.get("sim_time_s", 0.0)),
            distance=float(report.get("distance_travelled_m", 0.0)),
        )
        if report.get("stair_model"):
            outcome["stair_model"] = report["stair_model"]["by_front_touchdown"]
    except Exception as error:  # noqa: BLE001 - reported per trial, never hidden
        outcome["error"] = f"{type(error).__name__}: {error}"
        outcome["traceback"] = traceback.format_exc()
    outcome["wall_time"] = time.perf_counter() - wall_start
    return {**task["row"], **outcome}
