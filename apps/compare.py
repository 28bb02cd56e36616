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
fig8_balance.png, fig9_torques.png, metrics.md and metrics.json (pitch/roll RMS error, COM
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

# name: (scenario, YAML merged over it, figure label)
RUNS = {
    "stairs_baseline": ("stairs_blind_15cm", "{controller: {baseline: true}}", "baseline"),
    "stairs_modified": ("stairs_blind_15cm", "", "modified"),
    "heuristics_off": ("trot_flat", "{command: !VelocitySchedule {points: [[1.5, 0.2, 0, 0], "
                       "[4.0, 0.5, 0, 0], [6.5, 0.8, 0, 0]]}, "
                       "controller: {wbic: false, pitch_roll_heuristics: false}, "
                       "duration: 9.0}",
                       "heuristics off"),
    "heuristics_on": ("trot_flat", "{command: !VelocitySchedule {points: [[1.5, 0.2, 0, 0], "
                      "[4.0, 0.5, 0, 0], [6.5, 0.8, 0, 0]]}, "
                      "controller: {wbic: false, pitch_roll_heuristics: true, "
                      "heuristics_file: models/a1/heuristics_leg_controller.yaml}, "
                      "duration: 9.0}",
                      "heuristics on"),
    "obstacle_baseline": ("trot_flat", "{terrain: !Step {height: 0.06, x: 0.55, depth: 2.0, "
                          "width: 2.0}, command: !ConstantVelocity {vx: 0.3, start_time: 1.0}, "
                          "controller: {baseline: true, whole_body: {swing_height: 0.10}}, "
                          "duration: 5.0}", "baseline"),
    "obstacle_modified": ("trot_flat", "{terrain: !Step {height: 0.06, x: 0.55, depth: 2.0, "
                          "width: 2.0}, command: !ConstantVelocity {vx: 0.3, start_time: 1.0}, "
                          "controller: {early_contact: true, whole_body: {swing_height: "
                          "0.10}}, duration: 5.0}", "modified"),
    "balance_baseline": ("balance_step", "{controller: {baseline: true}}", "baseline"),
    "balance_modified": ("balance_step", "", "modified"),
}
FR = 0  # leg index (FR, FL, RR, RL)
LOG_PERIOD = 0.002


def run_one(task):
    """Worker: one run, writing its report and logs; returns the report."""
    from quad_drake.scenario import load_scenario
    from quad_drake.simulation.runner import RunOptions, run_scenario

    name, scenario_name, text, out, seed = task
    scenario = load_scenario(scenario_name=scenario_name, scenario_text=text)
    scenario.seed = seed
    runs = Path(out) / "runs"
    report = run_scenario(scenario, scenario_name, RunOptions(
        report_path=runs / f"{name}.json", logs_path=runs / f"{name}.npz",
        log_period=LOG_PERIOD))
    return name, report


def _joint_torques(logs, scenario_name, text):
    """Actuation log reordered to project joint order (FR, FL, RR, RL x hip, thigh, calf)."""
    from quad_drake.scenario import load_scenario, make_diagram

    sim = make_diagram(load_scenario(scenario_name=scenario_name, scenario_text=text))
    return logs["actuation"][:, sim.index_maps.actuator_from_project]


def _pitch(quaternions):
    from quad_drake.common.rotations import roll_pitch_yaw

    return np.array([roll_pitch_yaw(q)[1] for q in quaternions])


def metrics_row(name, report, torques):
    hips = np.abs(torques[:, 0::3]) if torques.size else np.zeros((1, 4))
    return {"run": name, "fell": report["fell"], "fall_reason": report["fall_reason"],
            "success": report["success"], "steps_climbed": report["steps_climbed"],
            "pitch_rms_error_rad": report["pitch_rms_error_rad"],
            "roll_rms_error_rad": report["roll_rms_error_rad"],
            "com_height_rms_error_m": report["base_height_rms_error_m"],
            "height_above_terrain_rms_error_m": report["base_height_above_terrain_rms_error_m"],
            "peak_hip_torque_nm": float(hips.max()),
            "peak_fr_torque_nm": float(np.abs(torques[:, 0:3]).max()) if torques.size else 0.0,
            "distance_m": report["distance_travelled_m"]}


def _fmt(value, scale=1.0, digits=3):
    return "-" if value is None else f"{value * scale:.{digits}f}"


def metrics_markdown(rows) -> str:
    lines = ["| run | fell | success | steps | pitch rms (rad) | roll rms (rad) | "
             "COM height rms vs reference (cm) | base height above terrain rms (cm) | "
             "peak hip torque (N m) | peak FR torque (N m) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        lines.append(
            f"| {row['run']} | {'yes: ' + row['fall_reason'] if row['fell'] else 'no'} | "
            f"{'yes' if row['success'] else 'no'} | {row['steps_climbed']} | "
            f"{_fmt(row['pitch_rms_error_rad'])} | {_fmt(row['roll_rms_error_rad'])} | "
            f"{_fmt(row['com_height_rms_error_m'], 100, 1)} | "
            f"{_fmt(row['height_above_terrain_rms_error_m'], 100, 1)} | "
            f"{row['peak_hip_torque_nm']:.1f} | {row['peak_fr_torque_nm']:.1f} |")
    return "\n".join(lines) + "\n"


def _save(fig, axes, path: Path, title):
    """The figures' common tail: time axis label on the bottom panel, title, file."""
    import matplotlib.pyplot as plt

    if axes is not None:
        axes[-1].set_xlabel("t [s]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_all(out: Path, logs: dict, reports: dict, torques: dict):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from quad_drake.scenario import load_scenario

    colors = {"baseline": "tab:red", "modified": "tab:blue", "heuristics off": "tab:red",
              "heuristics on": "tab:blue"}

    # Fig. 4: body height vs x on the stairs, and the linear fit (the global heuristic).
    stairs = load_scenario(scenario_name="stairs_blind_15cm").terrain
    fig, ax = plt.subplots(figsize=(7, 4))
    xs = np.linspace(-0.2, 3.0, 600)
    ax.fill_between(xs, 0, stairs.height_at(xs, np.zeros_like(xs)), color="0.85",
                    label="stairs")
    for name in ("stairs_baseline", "stairs_modified"):
        label = RUNS[name][2]
        state = logs[name]["state"]
        ax.plot(state[:, 4], state[:, 6], color=colors[label], label=f"{label} body height")
    state = logs["stairs_modified"]["state"]
    on_stairs = (state[:, 4] > stairs.start_x) & (state[:, 4] < stairs.start_x
                                                  + stairs.edges_u()[-1])
    if on_stairs.sum() > 10:
        slope, intercept = np.polyfit(state[on_stairs, 4], state[on_stairs, 6], 1)
        span = state[on_stairs, 4]
        ax.plot(span, slope * span + intercept, "k--",
                label=f"linear fit (modified): z = {slope:.3f} x {intercept:+.3f}")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("base height z [m]")
    ax.set_title("Fig. 4 analogue: body height vs position on 15 cm stairs")
    ax.legend(loc="upper left", fontsize=8)
    _save(fig, None, out / "fig4_body_height.png", None)

    # Fig. 5: desired vs actual pitch, heuristics off / on.
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for ax, name in zip(axes, ("heuristics_off", "heuristics_on")):
        log = logs[name]
        reference = log["reference_trajectory"]
        ax.plot(log["reference_trajectory_t"], reference[:, 1], "k--", label="desired pitch")
        ax.plot(log["state_t"], _pitch(log["state"][:, 0:4]), color=colors[RUNS[name][2]],
                label="actual pitch")
        command = log["command"]
        twin = ax.twinx()
        twin.plot(log["command_t"], command[:, 0], color="0.6", lw=0.8)
        twin.set_ylabel("commanded vx [m/s]", color="0.5")
        ax.set_ylabel("pitch [rad]")
        ax.set_title(f"{RUNS[name][2]}: pitch rms error "
                     f"{_fmt(reports[name]['pitch_rms_error_rad'])} rad", fontsize=9)
        ax.legend(loc="lower left", fontsize=8)
    _save(fig, axes, out / "fig5_pitch_heuristics.png",
          "Fig. 5 analogue: pitch with and without the velocity heuristics")

    # Fig. 6: FR swing phase vs its contact sensor at the unseen platform.
    fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for ax, name in zip(axes, ("obstacle_baseline", "obstacle_modified")):
        log = logs[name]
        t = log["swing_progress_t"]
        ax.plot(t, log["swing_progress"][:, FR], color="tab:red", label="FR swing phase")
        ax.plot(log["detected_contact_t"], log["detected_contact"][:, FR], color="tab:blue",
                label="FR contact sensor (binarised)")
        ax.set_ylabel(RUNS[name][2])
        ax.set_xlim(1.8, 3.8)
        ax.legend(loc="upper right", fontsize=8)
    _save(fig, axes, out / "fig6_early_contact.png",
          "Fig. 6 analogue: swing phase vs contact at an unexpected 6 cm platform")

    # Fig. 8: balance case, COM height vs x and the feet's vertical forces.
    fig, axes = plt.subplots(3, 1, figsize=(7, 7))
    for name in ("balance_baseline", "balance_modified"):
        label = RUNS[name][2]
        state = logs[name]["state"]
        axes[0].plot(state[:, 4], state[:, 6], color=colors[label], label=label)
    axes[0].set_xlabel("x [m]")
    axes[0].set_ylabel("base height [m]")
    axes[0].legend(fontsize=8)
    for ax, name in zip(axes[1:], ("balance_baseline", "balance_modified")):
        log = logs[name]
        for leg, leg_name in enumerate(("FR", "FL", "RR", "RL")):
            ax.plot(log["foot_forces_t"], log["foot_forces"][:, leg], lw=0.8, label=leg_name)
        ax.set_ylabel(f"{RUNS[name][2]}: f_z [N]")
        ax.legend(loc="upper right", fontsize=7, ncol=4)
    _save(fig, axes, out / "fig8_balance.png",
          "Fig. 8 analogue: balance on a 10 cm block (right front paw)")

    # Fig. 9: front-right leg joint torques in the balance case.
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for joint, ax in enumerate(axes):
        for name in ("balance_baseline", "balance_modified"):
            t = logs[name]["actuation_t"]
            ax.plot(t, torques[name][:, FR * 3 + joint], color=colors[RUNS[name][2]],
                    lw=0.8, label=RUNS[name][2])
        ax.set_ylabel(["FR hip", "FR thigh", "FR calf"][joint] + " [N m]")
        ax.legend(loc="upper right", fontsize=8)
    _save(fig, axes, out / "fig9_torques.png",
          "Fig. 9 analogue: front-right leg joint torques, balance case")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("out/compare"),
                        help="output directory (default out/compare)")
    parser.add_argument("--workers", type=int, default=None,
                        help="parallel runs (default: one per core)")
    parser.add_argument("--seed", type=int, default=0, help="noise seed of every run")
    args = parser.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        print(f"error: --workers: must be >= 1, got {args.workers}", file=sys.stderr)
        raise SystemExit(2)
    args.out.mkdir(parents=True, exist_ok=True)
    tasks = [(name, scenario, text, str(args.out), args.seed)
             for name, (scenario, text, _) in RUNS.items()]
    workers = min(args.workers or os.cpu_count() or 1, len(tasks))
    reports = {}
    with multiprocessing.get_context("spawn").Pool(workers, maxtasksperchild=1) as pool:
        for name, report in pool.imap_unordered(run_one, tasks):
            reports[name] = report
            print(f"  {name}: {'fell (' + report['fall_reason'] + ')' if report['fell'] else 'ok'}"
                  f", {report['sim_time_s']:.1f} s", flush=True)
    logs = {name: dict(np.load(args.out / "runs" / f"{name}.npz")) for name in RUNS}
    torques = {name: _joint_torques(logs[name], *RUNS[name][:2]) for name in RUNS}
    plot_all(args.out, logs, reports, torques)
    rows = [metrics_row(name, reports[name], torques[name]) for name in RUNS]
    table = metrics_markdown(rows)
    (args.out / "metrics.md").write_text(table)
    (args.out / "metrics.json").write_text(json.dumps(rows, indent=2) + "\n")
    print(table)
    print(f"figures and metrics in {args.out}")


if __name__ == "__main__":
    main()
