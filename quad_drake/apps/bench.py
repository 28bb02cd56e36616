"""Benchmarks: medians over repeats, and ratios to a baseline measured in the same run.

    python apps/bench.py [plant|mpc|wbic|loop|map|sweep|all|profile] [--repeats N]
                         [--sim-seconds S] [--loop-scenario NAME] [--json PATH]

plant: the plant-only real-time factor -- the A1 standing on the stairs terrain, 1 ms, point
    contact, held by Drake's implicit actuator PD towards a constant posture, no Python
    systems.
    This is the baseline every later performance ratio divides by.
mpc: convex MPC solve times (program update + solve) over >= 1000 solves, per solver:
    Drake's Clarabel (production), Drake's OSQP, and the clarabel package directly;
    mpc_<solver> replayed from a recorded trot (trot_flat's MPC inputs every 30 ms),
    mpc_stairs_<solver> from a recorded blind climb (stairs_blind_15cm's first 8 s).
map: perception (F5): the terrain mapper's time per depth frame and the closed-loop
    real-time factor of stairs_perceptive_15cm (camera rendered by VTK), with its ratio
    (row loop_perception).
wbic: the loop scenario with WBIC and with the J^T f leg controller: body orientation,
    height and velocity errors of both (WBIC must not be worse), the WBIC tick (Pinocchio
    terms + QP, and the whole tick: tasks, terms and QP), and each one's real-time factor
    over plant-only.
loop: the closed-loop real-time factor of a scenario's whole Diagram (default trot_flat),
    reported as a ratio to `plant` from the same run; loop_stairs: the same for
    stairs_blind_15cm; loop_stairs_floor: loop_stairs's Diagram with every Python callback a
    no-op, the floor its design sets (the plant, Drake's systems and events, and each
    Python output's and event's dispatch), with the bindings' costs (python_callbacks_per_tick,
    output_recompute_us, input_eval_us); estimator: the state estimator's tick in
    loop_stairs (the LinearKalmanFilter's discrete update, its port reads included).
sweep: sweep_scaling, the wall time of the same small sweep (4 stairs_blind_15cm trials of
    3 s, whatever --sim-seconds) on 1 and on 2 worker processes, and the speedup.
profile: where the closed loop's CPU time goes (--loop-scenario, --sim-seconds): each
    system's share of the run's CPU time, and the rest (Drake's plant and events, the
    bindings and the Python around them); not part of `all`.

Each benchmark runs in its own process (so peak memory is its own); the table and the JSON
give {name: {median_ms, p99_ms, count, realtime_factor, peak_rss_mb, what, ...}}. The
closed-loop rows (loop, loop_stairs, loop_perception) add ratio_to_plant_only,
cpu_s_per_sim_s (the process's CPU seconds per simulated second) and
controller_cpu_s_per_sim_s (the timed Python systems' CPU seconds per simulated second,
sensors and fall monitor included); sweep_scaling adds wall_s_1_worker, wall_s_2_workers
and speedup [s, s, -], and each run's CPU time (cpu_s_1_worker, ...: with the workers') and
mean trial wall time [s].
"""

import argparse
import json
import sys
from pathlib import Path

from quad_drake.analysis.benchmarks import run_isolated

STAIRS = "stairs_blind_15cm"
"""The blind stairs climb of loop_stairs and estimator (the main job)."""


def main(argv: list[str] | None = None) -> int:
    """python apps/bench.py (quad-bench): 0, or 2 on bad input."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "which",
        nargs="?",
        default="all",
        choices=["plant", "mpc", "wbic", "loop", "map", "sweep", "all", "profile"],
    )
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--sim-seconds", type=float, default=3.0)
    parser.add_argument("--loop-scenario", default="trot_flat")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.sim_seconds <= 0:
        print("error: --repeats must be >= 1 and --sim-seconds > 0", file=sys.stderr)
        return 2
    if args.which == "profile":
        return _print_profile(
            run_isolated("profile", sim_seconds=args.sim_seconds, scenario_name=args.loop_scenario),
            args.json,
        )
    results = {}
    # The baseline is always measured, so every ratio divides by this run's number.
    results["plant"] = run_isolated("plant", sim_seconds=args.sim_seconds, repeats=args.repeats)
    if args.which in ("mpc", "all"):
        results.update(run_isolated("mpc", sim_seconds=args.sim_seconds, repeats=args.repeats))
    if args.which in ("wbic", "all"):
        rows = run_isolated(
            "wbic",
            sim_seconds=max(args.sim_seconds, 5.0),
            repeats=1,
            scenario_name=args.loop_scenario,
        )
        for row in rows.values():
            row["ratio_to_plant_only"] = (
                row["realtime_factor"] / results["plant"]["realtime_factor"]
            )
        results.update(rows)
    if args.which in ("map", "all"):
        # Perception (F5): the mapper's time per depth frame, and the closed loop with the
        # camera rendering (VTK) and the map in it.
        loop = run_isolated(
            "loop",
            sim_seconds=args.sim_seconds,
            repeats=args.repeats,
            scenario_name="stairs_perceptive_15cm",
        )
        loop["ratio_to_plant_only"] = loop["realtime_factor"] / results["plant"]["realtime_factor"]
        mapper = loop["timing"]["terrain_mapper"]
        results["map"] = {
            "median_ms": mapper["median_ms"],
            "p99_ms": mapper["p99_ms"],
            "count": mapper["count"],
            "realtime_factor": float("nan"),
            "peak_rss_mb": loop["peak_rss_mb"],
            "what": "terrain_mapper update per depth frame (64x48 px, 2 m x 2 m at 2 cm)",
        }
        loop["what"] += " (perception on)"
        results["loop_perception"] = loop
    if args.which in ("loop", "all"):
        for name, scenario_name in (("loop", args.loop_scenario), ("loop_stairs", STAIRS)):
            loop = run_isolated(
                "loop",
                sim_seconds=args.sim_seconds,
                repeats=args.repeats,
                scenario_name=scenario_name,
            )
            loop["ratio_to_plant_only"] = (
                loop["realtime_factor"] / results["plant"]["realtime_factor"]
            )
            results[name] = loop
        floor = run_isolated(
            "floor", sim_seconds=args.sim_seconds, repeats=args.repeats, scenario_name=STAIRS
        )
        floor["ratio_to_plant_only"] = (
            floor["realtime_factor"] / results["plant"]["realtime_factor"]
        )
        results["loop_stairs_floor"] = floor
        estimator = results["loop_stairs"]["timing"]["state_estimator"]
        results["estimator"] = {
            "median_ms": estimator["median_ms"],
            "p99_ms": estimator["p99_ms"],
            "count": estimator["count"],
            "realtime_factor": float("nan"),
            "peak_rss_mb": results["loop_stairs"]["peak_rss_mb"],
            "what": f"state_estimator tick in '{STAIRS}': the LinearKalmanFilter's discrete "
            "update, its port reads (IMU, encoders) included",
        }
    if args.which in ("sweep", "all"):
        results["sweep_scaling"] = run_isolated("sweep")
    print(
        f"{'benchmark':<26} {'median_ms':>10} {'p99_ms':>8} {'count':>6} {'RTF':>6} "
        f"{'ratio':>6} {'peak MB':>8}  what"
    )
    for name, row in results.items():
        ratio = row.get("ratio_to_plant_only", 1.0 if name == "plant" else float("nan"))
        if "pitch_rms_error_rad" in row:
            extra = (
                f" | pitch {row['pitch_rms_error_rad']:.3f} roll "
                f"{row['roll_rms_error_rad']:.3f} rad rms, height "
                f"{row['base_height_rms_error_m'] * 100:.1f} cm, velocity "
                f"{row['velocity_tracking_rms_mps']:.3f} m/s"
            )
            if "dynamics_plus_qp_median_ms" in row:
                extra += f", Pinocchio+QP {row['dynamics_plus_qp_median_ms']:.3f} ms"
            row["what"] += extra
        print(
            f"{name:<26} {row['median_ms']:>10.4f} {row['p99_ms']:>8.4f} {row['count']:>6d} "
            f"{row['realtime_factor']:>6.2f} {ratio:>6.2f} {row['peak_rss_mb']:>8.0f}  "
            f"{row['what']}{_details(row)}"
        )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


def _details(row: dict) -> str:
    """The table's extra text for a closed-loop, floor or sweep row: CPU seconds per
    simulated second, the bindings' costs, or the sweep's wall times [s] and speedup (empty
    for other rows)."""
    if "controller_cpu_s_per_sim_s" in row:
        return (
            f" | CPU {row['cpu_s_per_sim_s']:.3f} s/s, timed systems "
            f"{row['controller_cpu_s_per_sim_s']:.3f} s/s"
        )
    if "python_callbacks_per_tick" in row:
        return (
            f" | CPU {row['cpu_s_per_sim_s']:.3f} s/s; the loop calls "
            f"{row['python_callbacks_per_tick']:.0f} Python callbacks per 2 ms tick, each a "
            f"{row['output_recompute_us']:.1f} us dispatch, each input read "
            f"{row['input_eval_us']:.1f} us"
        )
    if "speedup" in row:
        return (
            f" | 1 worker {row['wall_s_1_worker']:.1f} s ({row['cpu_s_1_worker']:.1f} s CPU), "
            f"2 workers {row['wall_s_2_workers']:.1f} s ({row['cpu_s_2_workers']:.1f} s CPU), "
            f"speedup {row['speedup']:.2f}"
        )
    return ""


def _print_profile(profile: dict, json_path: Path | None) -> int:
    """Prints the CPU profile as a table, largest share first; writes it as JSON if asked."""
    print(
        f"closed loop '{profile['scenario']}', {profile['sim_seconds']:g} s simulated: "
        f"{profile['cpu_s']:.2f} s CPU ({profile['cpu_s_per_sim_s']:.3f} s per simulated "
        f"second), {profile['wall_s']:.2f} s wall"
    )
    print(f"{'part':<28} {'CPU s':>7} {'share':>6} {'calls':>7} {'median ms':>9}")
    rows = sorted(profile["systems"].items(), key=lambda item: -item[1]["cpu_s"])
    for name, row in rows:
        label = name if row["part_of"] is None else f"  ({row['part_of']}) {name}"
        print(
            f"{label:<28} {row['cpu_s']:>7.3f} {100 * row['share']:>5.1f}% "
            f"{row['count']:>7d} {row['median_ms']:>9.4f}"
        )
    rest = profile["rest_share"]
    print(f"{'Drake and the rest':<28} {rest * profile['cpu_s']:>7.3f} {100 * rest:>5.1f}%")
    if json_path:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(profile, indent=2) + "\n")
        print(f"wrote {json_path}")
    return 0
