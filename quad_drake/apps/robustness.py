"""What the robot survives, as a matrix (F9): pushes of growing impulse while trotting and
mid-climb, lateral and forward, landed at every phase of the stride; a payload trotting
and climbing, a lost foot sensor, a lost IMU, a biased gyroscope, the MPC's and the WBIC's
solvers failing, a weak motor, low friction and rough ground.

    python apps/robustness.py [--impulses 4,8,12,16] [--stairs-impulses 8,16]
                              [--phases 10] [--only TEXT,...] [--workers K]
                              [--backend pool|ray [--address A]] [--out out/robustness]

Each case runs --phases trials of trot_flat (0.5 m/s), or of stairs_perceptive_15cm for the
climb's cases, the events starting at phases spread over one gait cycle (from 3 s on, or
6 s on the flight); pushes are 0.1 s long in the world frame. A trial survives when the
robot has not fallen 2.5 s after its event began; the loaded climb, when it reached the top
(quad_drake/analysis/robustness.py).
Writes in DIR: results.json (every trial and the summary), table.md and survival.png
(survival against impulse with 95 % Wilson intervals), and prints the table.
Exit status: 0, or 2 on bad input.
"""

import argparse
import json
import os
import time
from pathlib import Path

from quad_drake.analysis import robustness
from quad_drake.analysis.process_pool import results_as_completed
from quad_drake.analysis.progress import batch_progress


def main(argv: list[str] | None = None) -> int:
    """python apps/robustness.py (quad-robustness): 0, or 2 on bad input."""
    from quad_drake.cli import add_backend_arguments, backend_from_arguments, fail, number_list
    from quad_drake.scenario import load_scenario

    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--impulses", default="4,8,12,16", help="push impulses [N s], trotting")
    parser.add_argument(
        "--stairs-impulses", default="8,16", help="push impulses [N s] mid-climb ('' for none)"
    )
    parser.add_argument("--phases", type=int, default=10, help="trials (push phases) per case")
    parser.add_argument(
        "--only", default="", help="run only the cases whose name contains one of these texts"
    )
    parser.add_argument("--workers", type=int, default=None, help="default: one per core")
    parser.add_argument("--out", type=Path, default=Path("out/robustness"))
    add_backend_arguments(parser)
    args = parser.parse_args(argv)
    backend, address = backend_from_arguments(args)
    impulses = number_list(
        args.impulses,
        flag="--impulses",
        example="4,8,12",
        in_range=lambda value: 0 < value <= 100,
        range_text="in (0, 100] N s",
    )
    stairs_impulses = (
        number_list(
            args.stairs_impulses,
            flag="--stairs-impulses",
            example="8,16",
            in_range=lambda value: 0 < value <= 100,
            range_text="in (0, 100] N s",
        )
        if args.stairs_impulses.strip()
        else []
    )
    if args.phases < 1:
        fail(f"--phases: must be >= 1, got {args.phases}")
    if args.workers is not None and args.workers < 1:
        fail(f"--workers: must be >= 1, got {args.workers}")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        fail(f"--out: {args.out} cannot be created ({error.strerror})")
    cases = robustness.cases(impulses, stairs_impulses)
    if args.only.strip():
        wanted = [text.strip() for text in args.only.split(",") if text.strip()]
        cases = [case for case in cases if any(text in case.name for text in wanted)]
        if not cases:
            fail(f"--only: no case's name contains any of {wanted}")
    cycles = {
        name: load_scenario(scenario_name=name).controller.schedule.cycle_duration
        for name in {case.scenario for case in cases}
    }
    tasks = [
        {
            "case": case.name,
            "impulse_Ns": case.impulse,
            "direction": case.direction,
            "start_time": float(start),
            "scenario": case.scenario,
            "scenario_text": case.scenario_text(float(start), trial),
            "whole_run": case.whole_run,
        }
        for case in cases
        for trial, start in enumerate(
            robustness.push_starts(args.phases, cycles[case.scenario], case.first_event)
        )
    ]
    workers = min(args.workers or os.cpu_count() or 1, len(tasks))
    print(f"robustness: {len(tasks)} trials on {workers} worker(s)")
    start = time.perf_counter()
    results = []
    for done, result in enumerate(
        results_as_completed(
            robustness.run_trial, tasks, workers=workers, backend=backend, address=address
        ),
        start=1,
    ):
        results.append(result)
        outcome = (
            "survived"
            if result["survived"]
            else f"fell ({result['fall_reason']})"
            if result["fall_reason"]
            else "missed its goal"
        )
        progress = batch_progress(
            done=done,
            total=len(tasks),
            succeeded=sum(r["survived"] for r in results),
            elapsed=time.perf_counter() - start,
        )
        print(
            f"  [{done}/{len(tasks)}] {result['case']} at {result['start_time']:.3f} s: "
            f"{outcome} | {progress}",
            flush=True,
        )
    order = {task["case"]: index for index, task in enumerate(tasks)}
    results.sort(key=lambda r: (order[r["case"]], r["start_time"]))
    rows = robustness.summarize(results)
    table = robustness.markdown(rows)
    (args.out / "table.md").write_text(table)
    (args.out / "results.json").write_text(
        json.dumps({"summary": rows, "trials": results}, indent=2) + "\n"
    )
    robustness.plot(rows, args.out / "survival.png")
    print(table)
    print(f"wrote {args.out} ({time.perf_counter() - start:.0f} s wall)")
    return 0
