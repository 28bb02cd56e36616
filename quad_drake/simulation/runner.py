"""Runs a scenario: initial state, simulation (with progress), report, replay, outputs."""

import dataclasses
import json
import sys
import time
from pathlib import Path

from pydrake.common import RandomGenerator
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from quad_drake.common.timing import reset_timing
from quad_drake.robot.initial_state import initial_configuration
from quad_drake.scenario import Scenario, dump_scenario
from quad_drake.simulation.diagram_builder import make_diagram
from quad_drake.simulation.log_columns import JOINTS, signal_columns
from quad_drake.simulation.mcap_log import write_mcap
from quad_drake.simulation.report import SUCCESS_MARGIN_M, build_report
from quad_drake.terrain.terrains import Stairs
from quad_drake.visualization.follow_camera import follow_in_replay

# With stop_on_success, how long the base must stay past the goal before the run ends [s].
GOAL_HOLD_S = 1.0


@dataclasses.dataclass
class RunOptions:
    """How to run (not what): outputs, pacing, display."""

    duration: float | None = None
    meshcat: object | None = None
    html_path: Path | None = None
    report_path: Path | None = None
    logs_path: Path | None = None
    mcap_path: Path | None = None
    log_period: float = 0.01
    realtime_rate: float = 0.0
    progress: str = "off"


PROGRESS_MODES = ("off", "bar", "lines")
"""How a run shows its progress on stderr: not at all, a bar redrawn in place (a terminal),
or a line every PROGRESS_LINE_FRACTION of the simulated time (a pipe, a CI log)."""

PROGRESS_LINE_FRACTION = 0.1


def progress_mode(*, quiet: bool, stream=None) -> str:
    """The progress mode for a run: off with --quiet, a bar on a terminal, else lines."""
    stream = stream or sys.stderr
    if quiet:
        return "off"
    return "bar" if stream.isatty() else "lines"


class _Progress:
    def __init__(self, duration: float, mode: str):
        self._duration = duration
        self._mode = mode
        self._start = time.perf_counter()
        self._next_line = PROGRESS_LINE_FRACTION
        self._last_line = -1.0  # the simulated time of the last line written

    def update(self, sim_time: float, final: bool = False):
        if self._mode == "off":
            return
        elapsed = time.perf_counter() - self._start
        fraction = min(sim_time / self._duration, 1.0)
        rate = sim_time / elapsed if elapsed > 0 else 0.0
        if self._mode == "lines":
            due = fraction + 1e-9 >= self._next_line or (final and sim_time != self._last_line)
            if due:
                self._last_line = sim_time
                sys.stderr.write(
                    f"progress: {sim_time:.1f}/{self._duration:.1f} s simulated "
                    f"({100 * fraction:.0f} %), {rate:.1f}x real time\n"
                )
                sys.stderr.flush()
                while self._next_line <= fraction + 1e-9:
                    self._next_line += PROGRESS_LINE_FRACTION
            return
        bar = "#" * int(30 * fraction) + "-" * (30 - int(30 * fraction))
        sys.stderr.write(
            f"\r[{bar}] {sim_time:5.1f}/{self._duration:.1f} s sim, {rate:4.1f}x real time"
        )
        if final:
            sys.stderr.write("\n")
        sys.stderr.flush()


def prepare_simulator(scenario: Scenario, sim):
    """A Simulator over sim.diagram with the robot in its initial crouch."""
    simulator = Simulator(sim.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    # Every noise source (IMU, foot sensors) draws from the scenario's seed.
    sim.diagram.SetRandomContext(context, RandomGenerator(scenario.seed))
    plant_context = sim.plant.GetMyMutableContextFromRoot(context)
    if scenario.plant_mass_scale != 1.0:
        # Drake keeps the unit inertia, so scaling the mass scales the inertia with it.
        for index in sim.plant.GetBodyIndices(sim.model_instance):
            body = sim.plant.get_body(index)
            mass = body.get_mass(plant_context)
            if mass > 0:
                body.SetMass(plant_context, mass * scenario.plant_mass_scale)
    X_WB, joint_positions = initial_configuration(
        sim.robot, scenario.terrain, scenario.initial_state
    )
    floating_body = sim.plant.GetBodyByName(sim.robot.floating_body_name, sim.model_instance)
    sim.plant.SetFreeBodyPose(plant_context, floating_body, X_WB)
    q = sim.plant.GetPositions(plant_context)
    q[sim.index_maps.drake_q_joints] = joint_positions
    sim.plant.SetPositions(plant_context, q)
    return simulator


def _advance(sim, scenario: Scenario, simulator, duration: float, progress):
    """Advances in 0.1 s chunks to duration, or until a fall (with stop_on_fall), leaving
    the terrain, or the stairs' goal held for GOAL_HOLD_S (with stop_on_success)."""
    context = simulator.get_mutable_context()
    monitor_context = sim.fall_monitor.GetMyContextFromRoot(context)
    plant_context = sim.plant.GetMyContextFromRoot(context)
    chunk = 0.1
    goal_since = None
    while context.get_time() < duration - 1e-9:
        simulator.AdvanceTo(min(context.get_time() + chunk, duration))
        progress.update(context.get_time())
        record = sim.fall_monitor.fall_record_output.Eval(monitor_context)
        if (record.fell and scenario.stop_on_fall) or record.left_terrain:
            break
        if scenario.stop_on_success and isinstance(scenario.terrain, Stairs):
            base = sim.index_maps.drake_q_base  # quaternion wxyz, then p_WB
            x, y = sim.plant.GetPositions(plant_context)[base + 4 : base + 6]
            if not scenario.terrain.past_last_riser(x, y, SUCCESS_MARGIN_M):
                goal_since = None
            elif goal_since is None:
                goal_since = context.get_time()
            elif context.get_time() - goal_since >= GOAL_HOLD_S - 1e-9:
                break


def run_scenario(scenario: Scenario, name: str, options: RunOptions) -> dict:
    """Simulates the scenario and returns its report (also written where asked)."""
    reset_timing()
    duration = options.duration if options.duration is not None else scenario.duration
    sim = make_diagram(scenario, meshcat=options.meshcat, log_period=options.log_period)
    simulator = prepare_simulator(scenario, sim)
    simulator.set_target_realtime_rate(options.realtime_rate)
    context = simulator.get_mutable_context()
    monitor_context = sim.fall_monitor.GetMyContextFromRoot(context)
    recording = sim.visualizer is not None and options.html_path is not None
    if recording:
        sim.visualizer.StartRecording(set_transforms_while_recording=True)
    if options.progress not in PROGRESS_MODES:
        raise ValueError(f"progress: one of {', '.join(PROGRESS_MODES)}, got {options.progress!r}")
    progress = _Progress(duration, options.progress)
    wall_start = time.perf_counter()
    simulator.Initialize()
    first_camera_target = None
    if sim.follow_camera is not None:
        camera_context = sim.follow_camera.GetMyContextFromRoot(context)
        first_camera_target = sim.follow_camera.target(camera_context)
    interrupted = False
    try:
        _advance(sim, scenario, simulator, duration, progress)
    except KeyboardInterrupt:
        # Ctrl-C: the report and replay of what was simulated are still written.
        interrupted = True
    wall_time = time.perf_counter() - wall_start
    progress.update(context.get_time(), final=True)
    logs = {"state": sim.state_logger.FindLog(context)}
    logs.update({key: logger.FindLog(context) for key, logger in sim.loggers.items()})
    terrain_map = None
    if sim.controller.HasOutputPort("terrain_map"):
        terrain_map = sim.controller.GetOutputPort("terrain_map").Eval(
            sim.controller.GetMyContextFromRoot(context)
        )
    report = build_report(
        name=name,
        scenario=scenario,
        sim=sim,
        logs={key: (log.sample_times(), log.data()) for key, log in logs.items()},
        fall_record=sim.fall_monitor.fall_record_output.Eval(monitor_context),
        wall_time_s=wall_time,
        terrain_map=terrain_map,
    )
    if interrupted:
        report["interrupted"] = True
        report["success"] = False
    if recording:
        sim.visualizer.StopRecording()
        sim.visualizer.PublishRecording()
        if sim.follow_camera is not None:
            sim.follow_camera.frame_for_replay(first_camera_target)
        html = options.meshcat.StaticHtml()
        if sim.follow_camera is not None:
            html = follow_in_replay(html)
        options.html_path.parent.mkdir(parents=True, exist_ok=True)
        options.html_path.write_text(html)
        _write_scenario_next_to(options.html_path, scenario, name)
    columns = signal_columns(
        plant=sim.plant,
        horizon_steps=scenario.controller.mpc.horizon_steps,
        actuator_joints=[JOINTS[k] for k in sim.index_maps.actuator_from_project],
    )
    if options.logs_path is not None:
        write_logs(options.logs_path, logs, columns)
        _write_scenario_next_to(options.logs_path, scenario, name)
    if options.mcap_path is not None:
        write_mcap(options.mcap_path, sim=sim, logs=logs, report=report, log_columns=columns)
        _write_scenario_next_to(options.mcap_path, scenario, name)
    if options.report_path is not None:
        options.report_path.parent.mkdir(parents=True, exist_ok=True)
        options.report_path.write_text(json.dumps(report, indent=2) + "\n")
        _write_scenario_next_to(options.report_path, scenario, name)
    return report


def write_logs(path: Path, logs: dict, columns: dict):
    """Every signal log as `<name>_t` (sample times [s]), `<name>` (samples x size) and
    `<name>_columns` (its column names, simulation/log_columns.py) in one .npz (the plant
    state is `state`: Drake's [q, v] order)."""
    import numpy as np

    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {}
    for key, log in logs.items():
        arrays[f"{key}_t"] = log.sample_times()
        arrays[key] = log.data().T
        arrays[f"{key}_columns"] = np.array(columns[key])
    np.savez_compressed(path, **arrays)


def _write_scenario_next_to(path: Path, scenario: Scenario, name: str):
    """The resolved scenario, so every output says exactly what produced it."""
    target = path.with_name(path.stem + ".scenario.yaml")
    target.write_text(dump_scenario(scenario, name))
