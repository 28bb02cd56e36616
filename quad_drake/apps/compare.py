"""Baseline (MIT's controller) vs modified (the paper's changes and ours): the paper's
figures as PNG analogues, and a metrics table.

    python apps/compare.py [--out out/compare] [--workers K] [--seed N]

Runs (each once, in a 'spawn' process pool; the scenario travels as YAML text):
    stairs     stairs_blind_15cm, baseline and modified           -> Fig. 4
    heuristics velocity steps on flat ground, heuristics off / on -> Fig. 5 (with MIT's
               leg control, where the drift is large: with WBIC the identified correction
               is 0.003 rad per m/s, models/a1/heuristics.yaml; this one is
               models/a1/heuristics_leg_controller.yaml, identified with wbic false)
    obstacle   a trot onto an unseen 6 cm platform, both          -> Fig. 6
    balance    balance_step (the right front paw on a 10 cm block), both -> Fig. 8, Fig. 9
"baseline" is the scenario with controller.baseline true (ControllerConfig.resolved):
no early contact, walking plane, pitch/roll heuristics, global height heuristic, nor our
stairs additions; "modified" is the scenario as written.

Writes in DIR: fig4_body_height.png, fig5_pitch_heuristics.png, fig6_early_contact.png,
fig8_balance.png, fig9_torques.png, with the blind stair model on the climb
fig_stair_model.png (its risers found and predicted against the true ones), metrics.md and metrics.json (pitch/roll RMS error, COM
height RMS error against the controller's reference (which lives in the estimator's frame,
so it includes the Kalman filter's height drift) and the base height above the terrain
against the nominal (ground truth), peak hip torque, falls, per run), and
runs/<run>.{json,npz} with each run's report, resolved scenario and signal logs.
"""

import argparse
import json
import multiprocessing
import os
import sys
from pathlib import Path

import numpy as np

from quad_drake.analysis.paper_comparison import (
    COMPARISON_RUNS,
    comparison_run,
    joint_torques,
    metrics_markdown,
    metrics_row,
    run_one,
)
from quad_drake.analysis.paper_figures import plot_all, plot_stair_model
from quad_drake.scenario import load_scenario


def main(argv: list[str] | None = None) -> int:
    """python apps/compare.py (quad-compare): 0, or 2 on bad input."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=Path("out/compare"),
        help="output directory (default out/compare)",
    )
    parser.add_argument(
        "--workers", type=int, default=None, help="parallel runs (default: one per core)"
    )
    parser.add_argument("--seed", type=int, default=0, help="noise seed of every run")
    args = parser.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        print(f"error: --workers: must be >= 1, got {args.workers}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    tasks = [
        (run.name, run.scenario, run.scenario_text, str(args.out), args.seed)
        for run in COMPARISON_RUNS
    ]
    workers = min(args.workers or os.cpu_count() or 1, len(tasks))
    reports = {}
    with multiprocessing.get_context("spawn").Pool(workers, maxtasksperchild=1) as pool:
        for name, report in pool.imap_unordered(run_one, tasks):
            reports[name] = report
            print(
                f"  {name}: {'fell (' + report['fall_reason'] + ')' if report['fell'] else 'ok'}"
                f", {report['sim_time_s']:.1f} s",
                flush=True,
            )
    names = [run.name for run in COMPARISON_RUNS]
    logs = {name: dict(np.load(args.out / "runs" / f"{name}.npz")) for name in names}
    torques = {
        run.name: joint_torques(logs[run.name], run.scenario, run.scenario_text)
        for run in COMPARISON_RUNS
    }
    plot_all(args.out, logs, reports, torques)
    plot_stair_model(
        args.out / "fig_stair_model.png",
        logs["stairs_modified"],
        load_scenario(scenario_name=comparison_run("stairs_modified").scenario).terrain,
    )
    rows = [metrics_row(name, reports[name], torques[name]) for name in names]
    table = metrics_markdown(rows)
    (args.out / "metrics.md").write_text(table)
    (args.out / "metrics.json").write_text(json.dumps(rows, indent=2) + "\n")
    print(table)
    print(f"figures and metrics in {args.out}")
    return 0
