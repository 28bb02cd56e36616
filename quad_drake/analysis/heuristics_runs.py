"""The runs of the pitch/roll heuristics identification: a scenario commanded at one
constant velocity with a level reference, and its mean attitude once settled."""

import dataclasses
import math
import time

import numpy as np


def level_reference_scenario(scenario, *, vx: float, vy: float, start_time: float, duration: float):
    """The scenario commanded at !ConstantVelocity {vx, vy} [m/s] from start_time [s] for
    duration [s], with controller.pitch_roll_heuristics and walking_plane off (so the
    reference is level)."""
    from quad_drake.planning.commands import ConstantVelocity

    controller = dataclasses.replace(
        scenario.controller, pitch_roll_heuristics=False, walking_plane=False
    )
    return dataclasses.replace(
        scenario,
        controller=controller,
        duration=duration,
        command=ConstantVelocity(vx=vx, vy=vy, wz=0.0, start_time=start_time),
    )


def measure_attitude(task: dict) -> dict:
    """One scenario run at one (vx, vy) [m/s]: the mean measured attitude [rad] and velocity
    [m/s, yaw frame] over the settled window, and whether it fell. task: scenario_yaml
    (dump_typed of the Scenario, already configured), vx, vy, measure_from [s]. Runs in a
    pool worker (Drake objects do not pickle, so the scenario travels as YAML)."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RollPitchYaw, RotationMatrix

    from quad_drake.common.config_loading import load_typed
    from quad_drake.common.timing import reset_timing
    from quad_drake.scenario import Scenario
    from quad_drake.simulation.diagram_builder import make_diagram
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
        if scenario.stop_on_fall and sim.fall_monitor.fall_record_output.Eval(monitor_context).fell:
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
        v_W = states[index_maps.nq + start_v + 3 : index_maps.nq + start_v + 5, k]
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
        "vx": task["vx"],
        "vy": task["vy"],
        "fell": fell,
        "fall_reason": record.reason if fell else None,
        "fall_time_s": float(record.time) if fell else None,
        "sim_time_s": float(context.get_time()),
        "n": int(len(rpy)),
        "pitch": mean(rpy[:, 1]),
        "roll": mean(rpy[:, 0]),
        "pitch_std": std(rpy[:, 1]),
        "roll_std": std(rpy[:, 0]),
        "reference_pitch": reference_pitch,
        "reference_roll": reference_roll,
        "measured_vx": mean(v_yaw[:, 0]),
        "measured_vy": mean(v_yaw[:, 1]),
        "wall_time_s": time.perf_counter() - wall_start,
    }


def json_clean(value):
    """value with every non-finite float (nested in dicts and lists) as None, for JSON."""
    if isinstance(value, dict):
        return {key: json_clean(item) for key, item in value.items()}
    if isinstance(value, list):
        return [json_clean(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
