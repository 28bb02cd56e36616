"""The report JSON of one run (`--report`), computed from logs after the run.

Keys and what they measure:

- scenario, robot, seed, controller (stand | locomotion), estimator (its errors, below);
  sim_time_s (simulated), wall_time_s, realtime_factor.
- fell, fall_reason, fall_time_s: the FallMonitor's first fall (ground truth).
- left_terrain, left_terrain_time_s: the base reached the ground slab's edge (its own
  outcome, not a fall; the run stops there).
- interrupted: present (true) when Ctrl-C ended the run; the report covers what ran.
- disturbances: every disturbance applied, {kind, its keys} (a push also impulse_Ns).
- fallbacks: every fallback the controller took (locomotion): {component, action, count}
  for the MPC's kept plans and the WBIC's fallbacks, and {component: safe_stand, action,
  time_s, cause, outage_s} for a handover to the safe stand (control/safe_stand.py); the
  longest outages in safety {mpc_longest_outage_s, wbic_longest_outage_s}.
- success: no fall, not off the terrain, not interrupted, and the terrain's goal reached. Stairs: the base beyond the last riser
  (the top step's front edge when climbing) by 0.1 m, standing. Other terrains: no fall.
- final_base_position_W; distance_travelled_m: horizontal displacement of the base from its
  start; steps_climbed: risers behind the base at the end (stairs only, else 0).
- velocity_tracking_rms_mps: rms of |v_cmd - v| (horizontal, yaw frame) and
  yaw_rate_tracking_rms_radps of |wz_cmd - wz|, both from one second after the command
  first becomes non-zero (null when it never does).
- base_height_rms_error_m, pitch_rms_error_rad, roll_rms_error_rad: against the
  controller's own reference, after the rise. Locomotion: the body reference's COM height,
  pitch and roll (the MPC's first reference row); stand: the nominal height above the mean
  foot height, level trunk.
- base_height_above_terrain_rms_error_m: base height above the terrain beneath it minus the
  nominal standing height (against the terrain, not the controller).
- estimator: {mode, position_rms_m, velocity_rms_mps, height_rms_m} of the estimate
  against the plant's state after the rise (null for the stand controller, which uses
  none); mode "ground_truth" says the controller was fed the plant's state (ablation).
- mpc: {solves, failures} (locomotion); wbic: {ticks, fallbacks, saturated_ticks}: the
  whole-body controller's updates, those that fell back to the MPC forces or held the last
  command (QP failure, non-finite input), and those in which a joint torque was clamped to
  its limit (null without WBIC).
- terrain_map (perception, else null): {known_cells, height_rms_error_m,
  height_mean_error_m} of the final elevation map against the true terrain, over the known
  cells where the terrain is locally flat (the same height MAP_EDGE_CLEARANCE_M to either
  side: a cell at a riser holds its face too). The map lives in the estimate's frame, so
  this includes the estimator's drift, as the footholds see it.
- timing: {system: {count, median_ms, p99_ms, total_s, cpu_s}} for every timed callback (wall
  times; cpu_s its CPU time), plus
  `simulator` (wall time of the whole step loop).
"""

import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw, RotationMatrix

from quad_drake.analysis import stair_model_accuracy
from quad_drake.common.timing import timing_summary
from quad_drake.control.safe_stand import handover_record
from quad_drake.simulation.disturbances import disturbance_record
from quad_drake.terrain.terrains import Stairs

SUCCESS_MARGIN_M = 0.1
MAP_EDGE_CLEARANCE_M = 0.03
TRACKING_DELAY_S = 1.0


def _rms(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values**2))) if values.size else math.nan


def _clean(value):
    """NaN -> None, recursively, so the JSON has null where nothing was measured."""
    if isinstance(value, dict):
        return {key: _clean(item) for key, item in value.items()}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _rotations(quaternions):
    return [RotationMatrix(Quaternion(wxyz / np.linalg.norm(wxyz))) for wxyz in quaternions]


def _tracking_errors(times, commands, yaw, v_W, w_W):
    """(velocity rms, yaw-rate rms) from TRACKING_DELAY_S after the first command."""
    moving = np.flatnonzero(np.any(np.abs(commands) > 1e-9, axis=1))
    if moving.size == 0:
        return math.nan, math.nan
    window = times >= times[moving[0]] + TRACKING_DELAY_S
    c, s = np.cos(yaw), np.sin(yaw)
    v_yaw = np.stack([c * v_W[:, 0] + s * v_W[:, 1], -s * v_W[:, 0] + c * v_W[:, 1]], axis=1)
    velocity_error = np.linalg.norm(commands[:, :2] - v_yaw, axis=1)
    yaw_rate_error = commands[:, 2] - w_W[:, 2]
    return _rms(velocity_error[window]), _rms(yaw_rate_error[window])


def foot_positions_from_states(plant, model_instance, foot_frame_names, states) -> np.ndarray:
    """p_WF (N x 4 x 3) of the feet from logged plant states (N rows of q, or of [q, v])."""
    context = plant.CreateDefaultContext()
    frames = [plant.GetFrameByName(name, model_instance) for name in foot_frame_names]
    nq = plant.num_positions()
    result = np.empty((len(states), len(frames), 3))
    for row, state in enumerate(states):
        plant.SetPositions(context, state[:nq])
        for leg, frame in enumerate(frames):
            result[row, leg] = frame.CalcPoseInWorld(context).translation()
    return result


def map_errors(terrain_map, terrain) -> dict:
    """terrain_map's height errors against the true terrain (see module docstring)."""
    centers = terrain_map.cell_centers()[terrain_map.known()]
    heights = terrain_map.height[terrain_map.known()]
    x, y = centers[:, 0], centers[:, 1]
    truth = terrain.height_at(x, y)
    flat = np.ones(len(truth), dtype=bool)
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        flat &= (
            np.abs(
                terrain.height_at(x + dx * MAP_EDGE_CLEARANCE_M, y + dy * MAP_EDGE_CLEARANCE_M)
                - truth
            )
            < 1e-6
        )
    error = heights[flat] - truth[flat]
    return {
        "known_cells": int(len(heights)),
        "height_rms_error_m": _rms(error),
        "height_mean_error_m": float(np.mean(error)) if error.size else math.nan,
    }


def _fallbacks(logs, mpc: dict, wbic: dict | None) -> tuple[list, dict]:
    """(the fallbacks list, the safety record) of a locomotion run (module docstring)."""
    fallbacks = []
    if mpc["failures"]:
        fallbacks.append(
            {"component": "mpc", "action": "kept its previous plan", "count": mpc["failures"]}
        )
    if wbic is not None and wbic["fallbacks"]:
        fallbacks.append(
            {
                "component": "wbic",
                "action": "the MPC's forces or the previous command",
                "count": wbic["fallbacks"],
            }
        )
    _, status = logs["safety_status"]
    final = status[:, -1]
    handover = handover_record(final)
    if handover is not None:
        fallbacks.append(handover)
    safety = {
        "mpc_longest_outage_s": float(final[3]),
        "wbic_longest_outage_s": float(final[4]) if wbic is not None else None,
    }
    return fallbacks, safety


def build_report(*, name, scenario, sim, logs, fall_record, wall_time_s, terrain_map=None) -> dict:
    """The report dict. logs: {name: (times, data with samples as columns)};
    terrain_map: the final ElevationMap (perception) or None."""
    index_maps, robot, plant = sim.index_maps, sim.robot, sim.plant
    times, states = logs["state"]
    q = states[: index_maps.nq]
    v = states[index_maps.nq :]
    quaternions = np.array([index_maps.base_pose(q[:, k])[0] for k in range(q.shape[1])])
    base = np.array([index_maps.base_pose(q[:, k])[1] for k in range(q.shape[1])])
    rotations = _rotations(quaternions)
    rpy = np.array([RollPitchYaw(R).vector() for R in rotations])
    start = index_maps.drake_v_base
    w_W = v[start : start + 3].T
    v_W = v[start + 3 : start + 6].T
    locomotion = scenario.controller.mode == "locomotion"
    nominal = robot.nominal_base_height
    if locomotion:
        settle_time = scenario.controller.body.rise_duration + 0.5
        nominal += scenario.controller.body.height_offset
    else:
        settle_time = scenario.controller.stand.rise_duration + 0.5
        nominal += scenario.controller.stand.height_offset
    settled = times >= settle_time

    if locomotion:
        _, reference = logs["reference_trajectory"]
        reference = reference[:12].T  # first MPC row: [roll, pitch, yaw, p_WC, w, v]
        com = base + np.array([R.matrix() @ robot.p_BCom_nominal for R in rotations])
        height_error = com[:, 2] - reference[:, 5]
        pitch_error = rpy[:, 1] - reference[:, 1]
        roll_error = rpy[:, 0] - reference[:, 0]
    else:
        p_WF = foot_positions_from_states(plant, sim.model_instance, robot.foot_frame_names, q.T)
        mean_foot_z = p_WF[:, :, 2].mean(axis=1)
        height_error = base[:, 2] - (mean_foot_z - robot.foot_radius) - nominal
        pitch_error, roll_error = rpy[:, 1], rpy[:, 0]
    terrain_below = scenario.terrain.height_at(base[:, 0], base[:, 1])

    _, commands = logs["command"]
    velocity_rms, yaw_rate_rms = _tracking_errors(times, commands.T, rpy[:, 2], v_W, w_W)

    estimator = None
    mpc = None  # locomotion only
    if locomotion:
        _, estimate = logs["estimated_base_state"]
        estimate = estimate.T
        estimator = {
            "mode": scenario.controller.estimator,
            "position_rms_m": _rms(np.linalg.norm(estimate[settled, 4:7] - base[settled], axis=1)),
            "velocity_rms_mps": _rms(
                np.linalg.norm(estimate[settled, 10:13] - v_W[settled], axis=1)
            ),
            "height_rms_m": _rms(estimate[settled, 6] - base[settled, 2]),
        }
        if "mass_scale" in logs:
            # The weighing (estimation/mass_estimator.py) against the plant's true scale.
            _, scale = logs["mass_scale"]
            estimator["mass_scale"] = float(scale[0, -1])
            estimator["plant_mass_scale"] = float(scenario.plant_mass_scale)
        _, statistics = logs["mpc_statistics"]
        mpc = {"solves": int(statistics[0, -1]), "failures": int(statistics[1, -1])}
    wbic = None
    if "wbic_statistics" in logs:
        _, statistics = logs["wbic_statistics"]
        wbic = {
            "ticks": int(statistics[0, -1]),
            "fallbacks": int(statistics[1, -1]),
            "saturated_ticks": int(statistics[2, -1]),
        }

    fallbacks, safety = [], None
    if locomotion:
        fallbacks, safety = _fallbacks(logs, mpc, wbic)
    stair_model = None
    if "flight" in logs and isinstance(scenario.terrain, Stairs):
        # The blind stair model against the true flight, at each front touchdown.
        _, flight = logs["flight"]
        _, detected = logs["detected_contact"]
        _, estimate = logs["estimated_base_state"]
        rows = stair_model_accuracy.run_rows(
            times, flight.T, detected.T, estimate.T[:, 4:7], base, scenario.terrain
        )
        stair_model = {"risers_found": int(flight[2, -1]), "by_front_touchdown": rows}

    final = base[-1]
    fell = bool(fall_record.fell)
    left_terrain = bool(fall_record.left_terrain)
    success = not fell and not left_terrain
    steps_climbed = 0
    if isinstance(scenario.terrain, Stairs):
        steps_climbed = scenario.terrain.risers_passed(final[0], final[1])
        success = success and scenario.terrain.past_last_riser(final[0], final[1], SUCCESS_MARGIN_M)
    sim_time = float(times[-1]) if times.size else 0.0
    timing = timing_summary()
    timing["simulator"] = {
        "count": 1,
        "median_ms": wall_time_s * 1e3,
        "p99_ms": wall_time_s * 1e3,
        "total_s": wall_time_s,
    }
    report = {
        "scenario": name,
        "robot": scenario.robot.name,
        "seed": scenario.seed,
        "controller": scenario.controller.mode,
        "sim_time_s": sim_time,
        "wall_time_s": wall_time_s,
        "realtime_factor": sim_time / wall_time_s if wall_time_s > 0 else None,
        "fell": fell,
        "fall_reason": fall_record.reason if fell else None,
        "fall_time_s": fall_record.time if fell else None,
        "left_terrain": left_terrain,
        "left_terrain_time_s": fall_record.time if left_terrain else None,
        "success": bool(success),
        "final_base_position_W": [float(value) for value in final],
        "distance_travelled_m": float(np.linalg.norm(final[:2] - base[0, :2])),
        "steps_climbed": int(steps_climbed),
        "velocity_tracking_rms_mps": velocity_rms,
        "yaw_rate_tracking_rms_radps": yaw_rate_rms,
        "base_height_rms_error_m": _rms(height_error[settled]),
        "base_height_above_terrain_rms_error_m": _rms(
            base[settled, 2] - terrain_below[settled] - nominal
        ),
        "pitch_rms_error_rad": _rms(pitch_error[settled]),
        "roll_rms_error_rad": _rms(roll_error[settled]),
        "estimator": estimator,
        "mpc": mpc,
        "wbic": wbic,
        "terrain_map": None if terrain_map is None else map_errors(terrain_map, scenario.terrain),
        "disturbances": [disturbance_record(d) for d in scenario.disturbances],
        "fallbacks": fallbacks,
        "safety": safety,
        "stair_model": stair_model,
        "timing": timing,
    }
    return _clean(report)


def verdict(report: dict) -> str:
    """One line a person reads first."""
    if report["fell"]:
        return (
            f"FELL at t={report['fall_time_s']:.2f} s: {report['fall_reason']} "
            f"({report['scenario']}, {report['robot']})"
        )
    if report.get("left_terrain"):
        return (
            f"LEFT THE TERRAIN at t={report['left_terrain_time_s']:.2f} s (not a fall) "
            f"({report['scenario']}, {report['robot']})"
        )
    if report.get("interrupted"):
        return (
            f"INTERRUPTED at t={report['sim_time_s']:.2f} s (Ctrl-C) "
            f"({report['scenario']}, {report['robot']})"
        )
    outcome = "SUCCESS" if report["success"] else "NO FALL, GOAL NOT REACHED"
    stood = [f for f in report.get("fallbacks", []) if f["component"] == "safe_stand"]
    if stood:
        outcome += (
            f" (SAFE STAND from t={stood[0]['time_s']:.2f} s: the {stood[0]['cause']} "
            f"failed for {stood[0]['outage_s']:.2f} s)"
        )
    parts = [
        f"{outcome}: {report['scenario']} ({report['robot']}) for {report['sim_time_s']:.1f} s"
    ]
    if report["steps_climbed"]:
        parts.append(f"{report['steps_climbed']} steps climbed")
    if report["velocity_tracking_rms_mps"] is not None:
        parts.append(f"velocity error {report['velocity_tracking_rms_mps']:.2f} m/s rms")
    if report["base_height_rms_error_m"] is not None:
        parts.append(f"height error {report['base_height_rms_error_m'] * 100:.1f} cm rms")
    parts.append(f"{report['realtime_factor']:.1f}x real time")
    return ", ".join(parts)
