"""The benchmarks of apps/bench.py: the plant-only baseline, the convex MPC's solve times,
WBIC against the J^T f leg controller, a scenario's closed loop and a small sweep's scaling
with its workers, each in its own process."""

import multiprocessing
import resource
import time

import numpy as np

from quad_drake.analysis.dispatch_floor import dispatch_floor, loop_timing

PARTS = {
    "wbic_dynamics": "whole_body_controller",
    "wbic_tasks": "whole_body_controller",
    "wbic_qp": "whole_body_controller",
}
"""Timed names that are parts of another's callback (their wall time is inside their
parent's; their CPU time, as every timed name's, is their own)."""


def timed_cpu_seconds(timing: dict) -> float:
    """The timed systems' CPU time [s] in a run's timing (timing_summary's rows, each its own
    CPU time, nested timed calls excluded): the sum of every row's cpu_s (the report's
    simulator row has none)."""
    return sum(row["cpu_s"] for row in timing.values() if "cpu_s" in row)


def peak_rss_mb() -> float:
    """This process's peak resident memory [MB]."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def plant_only(sim_seconds: float, repeats: int) -> dict:
    """The plant-only baseline: the A1 standing on the stairs terrain, held by Drake's
    implicit actuator PD, simulated for sim_seconds [s], `repeats` times; time per 1 ms
    plant step [ms] and real-time factor."""
    from pydrake.multibody.plant import AddMultibodyPlant
    from pydrake.multibody.tree import PdControllerGains
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from quad_drake.robot.drake_plant import add_robot_to_plant
    from quad_drake.robot.index_maps import IndexMaps
    from quad_drake.robot.initial_state import initial_configuration
    from quad_drake.robot.model import Robot
    from quad_drake.scenario import load_scenario

    scenario = load_scenario(
        scenario_name="stairs_blind_15cm", scenario_text="initial_state: {crouch_fraction: 1.0}"
    )
    step_times, factors = [], []
    for _ in range(repeats):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
        robot = Robot(scenario.robot)
        instance = add_robot_to_plant(plant, scene_graph, robot, friction=scenario.friction)
        for joint_name in robot.joint_names:
            plant.GetJointActuatorByName(f"{joint_name}_motor", instance).set_controller_gains(
                PdControllerGains(p=60.0, d=2.0)
            )
        scenario.terrain.add_to_plant(plant, scenario.friction)
        plant.Finalize()
        maps = IndexMaps(robot=robot, plant=plant, model_instance=instance)
        posture = robot.nominal_joint_positions[maps.actuator_from_project]
        desired = builder.AddSystem(ConstantVectorSource(np.concatenate([posture, np.zeros(12)])))
        builder.Connect(desired.get_output_port(), plant.get_desired_state_input_port(instance))
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(12)))
        builder.Connect(zero.get_output_port(), plant.get_actuation_input_port(instance))
        diagram = builder.Build()
        simulator = Simulator(diagram)
        plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        X_WB, joints = initial_configuration(robot, scenario.terrain, scenario.initial_state)
        plant.SetFreeBodyPose(plant_context, plant.GetBodyByName(robot.floating_body_name), X_WB)
        q = plant.GetPositions(plant_context)
        q[maps.drake_q_joints] = joints
        plant.SetPositions(plant_context, q)
        simulator.Initialize()
        start = time.perf_counter()
        simulator.AdvanceTo(sim_seconds)
        wall = time.perf_counter() - start
        factors.append(sim_seconds / wall)
        step_times.append(wall / (sim_seconds / scenario.plant_config.time_step))
    return {
        "median_ms": float(np.median(step_times) * 1e3),
        "p99_ms": float(np.percentile(step_times, 99) * 1e3),
        "count": repeats,
        "realtime_factor": float(np.median(factors)),
        "realtime_factor_all": [float(f) for f in factors],
        "what": "plant-only 1 ms step (A1 standing on stairs, implicit PD), per step",
        "peak_rss_mb": peak_rss_mb(),
    }


def closed_loop(sim_seconds: float, repeats: int, scenario_name: str) -> dict:
    """The closed-loop real-time factor of a scenario's whole Diagram over sim_seconds [s],
    `repeats` times, with its wall time per 1 ms plant step [ms], its CPU time per simulated
    second (the process's over run_scenario, the Diagram's build and the report included,
    and the timed systems', timed_cpu_seconds; medians over the repeats) and the last
    run's timing."""
    from quad_drake.scenario import load_scenario
    from quad_drake.simulation.diagram_builder import make_diagram
    from quad_drake.simulation.runner import RunOptions, run_scenario

    scenario = load_scenario(scenario_name=scenario_name)
    # One build first, untimed: the first build's lazy imports (~0.2 s CPU) are not a run's.
    make_diagram(scenario)
    factors, reports, cpu_per_sim, systems_cpu_per_sim = [], [], [], []
    for _ in range(repeats):
        # run_scenario resets the timing registry, so each report's timing is its own run's.
        cpu_start = time.process_time()
        report = run_scenario(scenario, scenario_name, RunOptions(duration=sim_seconds))
        cpu = time.process_time() - cpu_start
        simulated = report["sim_time_s"]
        factors.append(report["realtime_factor"])
        cpu_per_sim.append(cpu / simulated)
        systems_cpu_per_sim.append(timed_cpu_seconds(report["timing"]) / simulated)
        reports.append(report)
    step_ms = [
        1e3 * sim_seconds / f / (sim_seconds / scenario.plant_config.time_step) for f in factors
    ]
    return {
        **loop_timing(step_ms, factors, cpu_per_sim),
        "controller_cpu_s_per_sim_s": float(np.median(systems_cpu_per_sim)),
        "scenario": scenario_name,
        "what": f"closed loop '{scenario_name}', wall time per 1 ms plant step",
        "fell": any(report["fell"] for report in reports),
        "timing": reports[-1]["timing"],
        "peak_rss_mb": peak_rss_mb(),
    }


def record_mpc_inputs(seconds: float, scenario_name: str = "trot_flat") -> tuple:
    """(scenario, robot, the MPC's inputs at each of its periodic solves) over `seconds`
    [s] of a run of the scenario: (x0, reference, foot positions, contact table), what
    ConvexMpcProblem.solve is given, each flat as its ConvexMpc input port."""
    from quad_drake.scenario import load_scenario
    from quad_drake.simulation.diagram_builder import make_diagram
    from quad_drake.simulation.runner import prepare_simulator

    scenario = load_scenario(scenario_name=scenario_name)
    sim = make_diagram(scenario)
    simulator = prepare_simulator(scenario, sim)
    mpc = sim.controller.GetSubsystemByName("convex_mpc")
    context = mpc.GetMyContextFromRoot(simulator.get_mutable_context())
    simulator.Initialize()
    records = []
    dt = scenario.controller.mpc.dt
    for k in range(1, int(seconds / dt)):
        simulator.AdvanceTo(k * dt)
        records.append(
            tuple(
                port.Eval(context).copy()
                for port in (
                    mpc.base_state_input,
                    mpc.reference_trajectory_input,
                    mpc.foot_positions_input,
                    mpc.contact_table_input,
                )
            )
        )
    return scenario, sim.robot, records


def mpc_solve_times(scenario, robot, records: list, solver: str, rounds: int) -> dict:
    """The convex MPC's update + solve times [ms] with `solver` (ConvexMpcProblem's) over
    `rounds` replays of recorded inputs (record_mpc_inputs'): {median_ms, p99_ms, count,
    failures}."""
    from quad_drake.control.convex_mpc_problem import ConvexMpcProblem

    params = scenario.controller.mpc
    n = params.horizon_steps
    problem = ConvexMpcProblem(
        mass=robot.mass,
        inertia_B=params.inertia_scale * robot.trunk_inertia_B,
        params=params,
        force_limits=scenario.controller.force_limits,
        solver=solver,
    )
    times, failures = [], 0
    for _ in range(rounds):
        for x0, reference, feet, table in records:
            start = time.perf_counter()
            solution = problem.solve(
                x0,
                reference.reshape(n, 12),
                feet.reshape(4, 3) - x0[3:6],
                table.reshape(n, 4),
                float(x0[2]),
            )
            times.append(time.perf_counter() - start)
            failures += not solution.success
    return {
        "median_ms": float(np.median(times) * 1e3),
        "p99_ms": float(np.percentile(times, 99) * 1e3),
        "count": len(times),
        "failures": failures,
    }


def mpc_replay(sim_seconds: float, repeats: int, stairs_seconds: float = 8.0) -> dict:
    """The convex MPC's update + solve times [ms] per solver over at least 1000 solves
    replayed from a recorded trot (trot_flat's MPC inputs, max(sim_seconds, 10) s: rows
    mpc_<solver>) and from a recorded blind stairs climb (stairs_blind_15cm's, its first
    stairs_seconds [s]: rows mpc_stairs_<solver>)."""
    results = {}
    for prefix, scenario_name, seconds in (
        ("mpc", "trot_flat", max(sim_seconds, 10.0)),
        ("mpc_stairs", "stairs_blind_15cm", stairs_seconds),
    ):
        scenario, robot, records = record_mpc_inputs(seconds, scenario_name)
        rounds = max(repeats, int(np.ceil(1000 / len(records))))
        for solver in ("clarabel", "osqp", "clarabel_direct"):
            row = mpc_solve_times(scenario, robot, records, solver, rounds)
            row.update(
                realtime_factor=float("nan"),
                what=f"MPC update+solve, {solver}, {len(records)} recorded '{scenario_name}' "
                f"states ({seconds:g} s)",
                peak_rss_mb=peak_rss_mb(),
            )
            results[f"{prefix}_{solver}"] = row
    return results


def wbic_compare(sim_seconds: float, repeats: int, scenario_name: str) -> dict:
    """The scenario with WBIC and with the J^T f leg controller, in one process."""
    from quad_drake.scenario import load_scenario
    from quad_drake.simulation.runner import RunOptions, run_scenario

    results = {}
    for wbic in (True, False):
        scenario = load_scenario(
            scenario_name=scenario_name, scenario_text=f"controller: {{wbic: {str(wbic).lower()}}}"
        )
        report = run_scenario(scenario, scenario_name, RunOptions(duration=sim_seconds))
        name = "wbic" if wbic else "legs_jtf"
        row = {
            "count": 1,
            "realtime_factor": report["realtime_factor"],
            "median_ms": float("nan"),
            "p99_ms": float("nan"),
            "pitch_rms_error_rad": report["pitch_rms_error_rad"],
            "roll_rms_error_rad": report["roll_rms_error_rad"],
            "base_height_rms_error_m": report["base_height_rms_error_m"],
            "velocity_tracking_rms_mps": report["velocity_tracking_rms_mps"],
            "fell": report["fell"],
            "what": f"'{scenario_name}' {sim_seconds:.0f} s, "
            + ("WBIC" if wbic else "swing impedance + stance J^T f"),
            "peak_rss_mb": peak_rss_mb(),
        }
        if wbic:
            timing = report["timing"]
            row["median_ms"] = timing["whole_body_controller"]["median_ms"]
            row["p99_ms"] = timing["whole_body_controller"]["p99_ms"]
            row["dynamics_plus_qp_median_ms"] = (
                timing["wbic_dynamics"]["median_ms"] + timing["wbic_qp"]["median_ms"]
            )
            row["tasks_median_ms"] = timing["wbic_tasks"]["median_ms"]
        else:
            row["median_ms"] = report["timing"]["leg_controller"]["median_ms"]
            row["p99_ms"] = report["timing"]["leg_controller"]["p99_ms"]
        results[name] = row
    return results


def cpu_profile(sim_seconds: float, scenario_name: str) -> dict:
    """The CPU time of a closed-loop run of the scenario's Diagram over sim_seconds [s], by
    system (each timed callback's own CPU time: the shares add up) and the rest (Drake's plant, events and
    bindings, and the Python around them): {cpu_s, wall_s, cpu_s_per_sim_s, systems: {name:
    {cpu_s, share, count, median_ms, part_of}}, rest_share}."""
    import time

    from quad_drake.common.timing import reset_timing, timing_summary
    from quad_drake.scenario import load_scenario
    from quad_drake.simulation.diagram_builder import make_diagram
    from quad_drake.simulation.runner import prepare_simulator

    scenario = load_scenario(scenario_name=scenario_name)
    sim = make_diagram(scenario)
    simulator = prepare_simulator(scenario, sim)
    simulator.Initialize()
    reset_timing()
    cpu_start, wall_start = time.process_time(), time.perf_counter()
    simulator.AdvanceTo(sim_seconds)
    cpu = time.process_time() - cpu_start
    wall = time.perf_counter() - wall_start
    systems = {}
    for name, row in timing_summary().items():
        systems[name] = {
            "cpu_s": row["cpu_s"],
            "share": row["cpu_s"] / cpu,
            "count": row["count"],
            "median_ms": row["median_ms"],
            "part_of": PARTS.get(name),
        }
    python = sum(row["cpu_s"] for row in systems.values())
    return {
        "scenario": scenario_name,
        "sim_seconds": sim_seconds,
        "cpu_s": cpu,
        "wall_s": wall,
        "cpu_s_per_sim_s": cpu / sim_seconds,
        "systems": systems,
        "rest_share": (cpu - python) / cpu,
        "peak_rss_mb": peak_rss_mb(),
    }


def sweep_scaling(trials: int = 4, trial_seconds: float = 3.0) -> dict:
    """The wall time [s] of the same small sweep (apps/sweep.py's run: stairs_blind_15cm at
    15 cm, the modified configuration, `trials` trials of trial_seconds [s] simulated, into
    a temporary directory) on 1 worker and on 2, the speedup wall(1) / wall(2), and per
    run its mean trial wall time [s] and its CPU time [s] (this process's and its workers').
    CPU / wall near 2 on 2 workers with a poor speedup: the workers do more work; near 1:
    they share one core (other load on the machine)."""
    import contextlib
    import io
    import tempfile
    from pathlib import Path

    from quad_drake.apps.sweep import run

    row = {}
    for workers, label in ((1, "1_worker"), (2, "2_workers")):
        cpu_start = _cpu_seconds_with_children()
        with (
            tempfile.TemporaryDirectory(prefix="quad_bench_sweep_") as out,
            contextlib.redirect_stdout(io.StringIO()),
        ):
            result = run(
                scenario_name="stairs_blind_15cm",
                step_heights=[0.15],
                trials=trials,
                configs=["modified"],
                workers=workers,
                duration=trial_seconds,
                out=Path(out),
                command_line="python apps/bench.py sweep",
            )
        if result["errors"]:
            raise RuntimeError(f"sweep on {workers} worker(s): {result['errors']} trial(s) raised")
        row[f"wall_s_{label}"] = result["wall_time"]
        row[f"cpu_s_{label}"] = _cpu_seconds_with_children() - cpu_start
        row[f"trial_wall_s_{label}"] = float(
            np.mean([trial["wall_time"] for trial in result["rows"]])
        )
    return {
        "median_ms": float("nan"),
        "p99_ms": float("nan"),
        "count": trials,
        "realtime_factor": float("nan"),
        **row,
        "speedup": row["wall_s_1_worker"] / row["wall_s_2_workers"],
        "what": f"sweep of {trials} stairs_blind_15cm trials x {trial_seconds:g} s, wall on "
        "1 and 2 workers",
        "peak_rss_mb": peak_rss_mb(),
    }


def _cpu_seconds_with_children() -> float:
    """This process's CPU time and its waited-for children's (user + system) [s]."""
    own, children = (
        resource.getrusage(who) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
    )
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _worker(queue, kind, kwargs):
    try:
        result = {
            "plant": plant_only,
            "loop": closed_loop,
            "floor": dispatch_floor,
            "mpc": mpc_replay,
            "wbic": wbic_compare,
            "profile": cpu_profile,
            "sweep": sweep_scaling,
        }[kind](**kwargs)
        queue.put((kind, result, None))
    except Exception as error:  # noqa: BLE001 (reported in the table)
        queue.put((kind, None, repr(error)))


def run_isolated(kind: str, **kwargs) -> dict:
    """The benchmark `kind` (plant, loop, floor, mpc, wbic, profile or sweep) with kwargs, run in
    its own 'spawn' process so that its peak memory is its own; raises RuntimeError when it
    failed."""
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    process = context.Process(target=_worker, args=(queue, kind, kwargs))
    process.start()
    _, result, error = queue.get()
    process.join()
    if error:
        raise RuntimeError(f"benchmark {kind} failed: {error}")
    return result
