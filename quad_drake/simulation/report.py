"""The report JSON of one run (DESIGN.md section 4), computed from logs after the run.

Keys and what they measure:

- scenario, robot, seed; sim_time_s (simulated), wall_time_s, realtime_factor.
- fell, fall_reason, fall_time_s: the FallMonitor's first fall (ground truth).
- success: no fall and the terrain's goal reached. Stairs: the base beyond the last riser
  (the top step's front edge when climbing) by 0.1 m, standing. Other terrains: no fall.
- final_base_position_W; distance_travelled_m: horizontal displacement of the base from its
  start; steps_climbed: risers behind the base at the end (stairs only, else 0).
- velocity_tracking_rms_mps, yaw_rate_tracking_rms_radps: null while no velocity command
  exists (the stand controller); F2 fills them after the first second of commanded motion.
- base_height_rms_error_m: base height error against the controller's own reference, the
  nominal standing height above the mean height of the feet (ground truth), after the rise;
  base_height_above_terrain_rms_error_m: the same against the terrain beneath the base.
- pitch_rms_error_rad, roll_rms_error_rad: against the controller's reference (level trunk
  for the stand controller), after the rise.
- estimator: null while the controller uses no state estimator (F2 adds one).
- timing: {system: {count, median_ms, p99_ms, total_s}} for every timed callback, plus
  `simulator` (wall time of the whole step loop).
"""

import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw

from quad_drake.common.timing import timing_summary
from quad_drake.terrain.terrains import Stairs

SUCCESS_MARGIN_M = 0.1


def _rms(values) -> float:
    values = np.asarray(values, dtype=float)
    return float(np.sqrt(np.mean(values**2))) if values.size else math.nan


def _nan_to_none(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def build_report(*, name, scenario, sim, times, states, fall_record, wall_time_s,
                 settle_time_s) -> dict:
    """The report dict. times/states: the state logger's samples (columns are samples)."""
    index_maps, robot, plant = sim.index_maps, sim.robot, sim.plant
    q = states[: index_maps.nq]
    base = np.array([index_maps.base_pose(q[:, k])[1] for k in range(q.shape[1])])
    rpy = np.array([
        RollPitchYaw(Quaternion(wxyz / np.linalg.norm(wxyz))).vector()
        for wxyz in (index_maps.base_pose(q[:, k])[0] for k in range(q.shape[1]))
    ])
    context = plant.CreateDefaultContext()
    foot_frames = [plant.GetFrameByName(name, sim.model_instance)
                   for name in robot.foot_frame_names]
    mean_foot_z = []
    for k in range(q.shape[1]):
        plant.SetPositions(context, q[:, k])
        mean_foot_z.append(np.mean([
            frame.CalcPoseInWorld(context).translation()[2] for frame in foot_frames]))
    mean_foot_z = np.array(mean_foot_z) - robot.foot_radius
    nominal = robot.nominal_base_height + scenario.controller.stand.height_offset
    settled = times >= settle_time_s
    terrain_below = scenario.terrain.height_at(base[:, 0], base[:, 1])
    final = base[-1]
    fell = bool(fall_record.fell)
    success = not fell
    steps_climbed = 0
    if isinstance(scenario.terrain, Stairs):
        steps_climbed = scenario.terrain.risers_passed(final[0], final[1])
        success = success and scenario.terrain.past_last_riser(
            final[0], final[1], SUCCESS_MARGIN_M)
    sim_time = float(times[-1]) if times.size else 0.0
    timing = timing_summary()
    timing["simulator"] = {"count": 1, "median_ms": wall_time_s * 1e3,
                           "p99_ms": wall_time_s * 1e3, "total_s": wall_time_s}
    report = {
        "scenario": name,
        "robot": scenario.robot.name,
        "seed": scenario.seed,
        "sim_time_s": sim_time,
        "wall_time_s": wall_time_s,
        "realtime_factor": sim_time / wall_time_s if wall_time_s > 0 else None,
        "fell": fell,
        "fall_reason": fall_record.reason if fell else None,
        "fall_time_s": fall_record.time if fell else None,
        "success": bool(success),
        "final_base_position_W": [float(v) for v in final],
        "distance_travelled_m": float(np.linalg.norm(final[:2] - base[0, :2])),
        "steps_climbed": int(steps_climbed),
        "velocity_tracking_rms_mps": None,
        "yaw_rate_tracking_rms_radps": None,
        "base_height_rms_error_m": _rms(base[settled, 2] - mean_foot_z[settled] - nominal),
        "base_height_above_terrain_rms_error_m": _rms(
            base[settled, 2] - terrain_below[settled] - nominal),
        "pitch_rms_error_rad": _rms(rpy[settled, 1]),
        "roll_rms_error_rad": _rms(rpy[settled, 0]),
        "estimator": None,
        "controller": "stand",
        "timing": timing,
    }
    return {key: _nan_to_none(value) for key, value in report.items()}


def verdict(report: dict) -> str:
    """One line a person reads first."""
    if report["fell"]:
        return (f"FELL at t={report['fall_time_s']:.2f} s: {report['fall_reason']} "
                f"({report['scenario']}, {report['robot']})")
    outcome = "SUCCESS" if report["success"] else "NO FALL, GOAL NOT REACHED"
    height = report["base_height_rms_error_m"]
    height_text = f", height error {height * 100:.1f} cm rms" if height is not None else ""
    return (f"{outcome}: {report['scenario']} ({report['robot']}) for {report['sim_time_s']:.1f} s"
            f", {report['steps_climbed']} steps climbed{height_text}, "
            f"{report['realtime_factor']:.1f}x real time")
