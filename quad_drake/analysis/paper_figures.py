"""The paper's figures as PNG analogues, drawn from the comparison's runs (Fig. 4 body
height on stairs, Fig. 5 pitch with the heuristics, Fig. 6 early contact, Fig. 8 balance,
Fig. 9 torques)."""

from pathlib import Path

import numpy as np

from quad_drake.analysis.paper_comparison import comparison_run

FRONT_RIGHT = 0
"""The front-right leg's index (FR, FL, RR, RL)."""

TROT_SETTLED_S = 2.0
"""[s] Fig. 5 measures the pitch from level from here on (the trot starts at 1.5 s)."""


DIFFERENCE_LABEL = "modified in stance (early contact), baseline still swinging"


def swing_differences(times, baseline_phase, modified_phase) -> list[tuple[float, float]]:
    """The (start, end) [s] spans in which the modified leg is in stance (phase 0) while the
    baseline's still swings, on the shared sample times."""
    n = min(len(times), len(baseline_phase), len(modified_phase))
    differ = (np.asarray(baseline_phase[:n]) > 0.01) & (np.asarray(modified_phase[:n]) <= 0.01)
    spans, start = [], None
    for k in range(n):
        if differ[k] and start is None:
            start = times[k]
        if start is not None and (not differ[k] or k == n - 1):
            spans.append((float(start), float(times[k])))
            start = None
    return spans


def _pitch(quaternions):
    from quad_drake.common.rotations import roll_pitch_yaw

    return np.array([roll_pitch_yaw(q)[1] for q in quaternions])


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


def plot_all(out: Path, logs: dict, reports: dict, torques: dict) -> None:
    """Writes fig4_body_height.png, fig5_pitch_heuristics.png, fig6_early_contact.png,
    fig8_balance.png and fig9_torques.png in out from the runs' logs, reports and joint
    torques (by run name, COMPARISON_RUNS)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from quad_drake.scenario import load_scenario

    colors = {
        "baseline": "tab:red",
        "modified": "tab:blue",
        "heuristics off": "tab:red",
        "heuristics on": "tab:blue",
    }

    # Fig. 4: body height vs x on the stairs, and the linear fit (the global heuristic).
    stairs = load_scenario(scenario_name="stairs_blind_15cm").terrain
    fig, ax = plt.subplots(figsize=(7, 4))
    xs = np.linspace(-0.2, 3.0, 600)
    ax.fill_between(xs, 0, stairs.height_at(xs, np.zeros_like(xs)), color="0.85", label="stairs")
    for name in ("stairs_baseline", "stairs_modified"):
        label = comparison_run(name).label
        state = logs[name]["state"]
        ax.plot(state[:, 4], state[:, 6], color=colors[label], label=f"{label} body height")
    state = logs["stairs_modified"]["state"]
    on_stairs = (state[:, 4] > stairs.start_x) & (
        state[:, 4] < stairs.start_x + stairs.edges_u()[-1]
    )
    if on_stairs.sum() > 10:
        slope, intercept = np.polyfit(state[on_stairs, 4], state[on_stairs, 6], 1)
        span = state[on_stairs, 4]
        ax.plot(
            span,
            slope * span + intercept,
            "k--",
            label=f"linear fit (modified): z = {slope:.3f} x {intercept:+.3f}",
        )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("base height z [m]")
    ax.set_title("Fig. 4 analogue: body height vs position on 15 cm stairs")
    ax.legend(loc="upper left", fontsize=8)
    _save(fig, None, out / "fig4_body_height.png", None)

    # Fig. 5: the trunk's pitch against level (the claim: with the heuristics it stays
    # near level), with the desired pitch (the heuristics' correction) for reference.
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, sharey=True)
    for ax, name in zip(axes, ("heuristics_off", "heuristics_on")):
        log = logs[name]
        pitch = _pitch(log["state"][:, 0:4])
        trotting = log["state_t"] >= TROT_SETTLED_S
        from_level = float(np.sqrt(np.mean(pitch[trotting] ** 2)))
        ax.axhline(0.0, color="k", lw=1.0, label="level (pitch 0)")
        ax.plot(
            log["reference_trajectory_t"],
            log["reference_trajectory"][:, 1],
            color="0.5",
            ls=":",
            label="desired pitch (the correction)",
        )
        ax.plot(
            log["state_t"], pitch, color=colors[comparison_run(name).label], label="actual pitch"
        )
        twin = ax.twinx()
        twin.plot(log["command_t"], log["command"][:, 0], color="0.75", lw=0.8)
        twin.set_ylabel("commanded vx [m/s]", color="0.5")
        ax.set_ylabel("pitch [rad]")
        ax.set_title(
            f"{comparison_run(name).label}: actual pitch {from_level:.3f} rad rms from level "
            f"(from {TROT_SETTLED_S:g} s)",
            fontsize=9,
        )
    axes[0].legend(loc="upper left", fontsize=8, ncol=3, bbox_to_anchor=(0.0, 1.32))
    _save(
        fig,
        axes,
        out / "fig5_pitch_heuristics.png",
        "Fig. 5 analogue: how level the trunk stays, with and without the velocity heuristics",
    )

    # Fig. 6: FR swing phase vs its contact sensor at the unseen platform; shaded where the
    # two controllers differ: the modified leg already in stance (early contact), the
    # baseline's still swinging.
    fig, axes = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    names = ("obstacle_baseline", "obstacle_modified")
    spans = swing_differences(
        logs[names[0]]["swing_progress_t"],
        logs[names[0]]["swing_progress"][:, FRONT_RIGHT],
        logs[names[1]]["swing_progress"][:, FRONT_RIGHT],
    )
    for ax, name in zip(axes, names):
        log = logs[name]
        for start, end in spans:
            ax.axvspan(start, end, color="tab:green", alpha=0.25, lw=0)
        ax.plot(
            log["swing_progress_t"],
            log["swing_progress"][:, FRONT_RIGHT],
            color="tab:red",
            label="FR swing phase",
        )
        ax.plot(
            log["detected_contact_t"],
            log["detected_contact"][:, FRONT_RIGHT],
            color="tab:blue",
            label="FR contact sensor",
        )
        ax.set_ylabel(comparison_run(name).label)
        ax.set_xlim(1.8, 3.8)
        ax.set_ylim(-0.05, 1.1)
    axes[0].fill_between([], [], color="tab:green", alpha=0.25, label=DIFFERENCE_LABEL)
    axes[0].legend(loc="lower right", fontsize=7, ncol=3, bbox_to_anchor=(1.0, 1.0))
    _save(
        fig,
        axes,
        out / "fig6_early_contact.png",
        "Fig. 6 analogue: swing phase vs contact at an unexpected 6 cm platform",
    )

    # Fig. 8: balance case, COM height vs x and the feet's vertical forces.
    fig, axes = plt.subplots(3, 1, figsize=(7, 7))
    for name in ("balance_baseline", "balance_modified"):
        label = comparison_run(name).label
        state = logs[name]["state"]
        axes[0].plot(state[:, 4], state[:, 6], color=colors[label], label=label)
    axes[0].set_xlabel("x [m]")
    axes[0].set_ylabel("base height [m]")
    axes[0].legend(fontsize=8)
    for ax, name in zip(axes[1:], ("balance_baseline", "balance_modified")):
        log = logs[name]
        for leg, leg_name in enumerate(("FR", "FL", "RR", "RL")):
            ax.plot(log["foot_forces_t"], log["foot_forces"][:, leg], lw=0.8, label=leg_name)
        ax.set_ylabel(f"{comparison_run(name).label}: f_z [N]")
        ax.legend(loc="lower right", fontsize=7, ncol=4, bbox_to_anchor=(1.0, 1.0))
    _save(
        fig,
        axes,
        out / "fig8_balance.png",
        "Fig. 8 analogue: balance on a 10 cm block (right front paw)",
    )

    # Fig. 9: front-right leg joint torques in the balance case.
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for joint, ax in enumerate(axes):
        for name in ("balance_baseline", "balance_modified"):
            t = logs[name]["actuation_t"]
            ax.plot(
                t,
                torques[name][:, FRONT_RIGHT * 3 + joint],
                color=colors[comparison_run(name).label],
                lw=0.8,
                label=comparison_run(name).label,
            )
        ax.set_ylabel(["FR hip", "FR thigh", "FR calf"][joint] + " [N m]")
    # One legend, above the panels, clear of the data.
    axes[0].legend(loc="lower right", fontsize=8, ncol=2, bbox_to_anchor=(1.0, 1.0))
    _save(
        fig,
        axes,
        out / "fig9_torques.png",
        "Fig. 9 analogue: front-right leg joint torques, balance case",
    )


def plot_stair_model(path: Path, log: dict, terrain) -> bool:
    """The blind stair model over a climb (F8): each riser's station along the flight as
    the model held it (found: solid; predicted: dotted) against the true risers moved into
    the estimator's frame (the frame the model and the controller live in), and the front
    feet, against time. Writes path; False (nothing written) without a flight log."""
    if "flight" not in log:
        return False
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from quad_drake.analysis.stair_model_accuracy import true_risers
    from quad_drake.terrain.stair_model import FLIGHT_RISERS

    t, flight = log["flight_t"], log["flight"]
    direction = flight[-1, 0:2]
    estimate = log["estimated_base_state"][:, 4:6]
    true_xy = log["state"][:, 4:6]
    drift = (estimate - true_xy[: len(estimate)]) @ direction
    stations, _ = true_risers(terrain, direction)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for k, station in enumerate(stations):
        ax.plot(t, station + drift, color="0.3", lw=1.0, label="true risers" if k == 0 else None)
    model = flight[:, 7 : 7 + FLIGHT_RISERS]
    found = flight[:, 2]
    for k in range(FLIGHT_RISERS):
        known = found > k
        ahead = ~known & np.isfinite(model[:, k])
        if known.any():
            ax.plot(
                t,
                np.where(known, model[:, k], np.nan),
                color="tab:blue",
                lw=1.6,
                label="found" if k == 0 else None,
            )
        if ahead.any():
            ax.plot(
                t,
                np.where(ahead, model[:, k], np.nan),
                ":",
                color="tab:orange",
                lw=1.6,
                label="predicted" if k == 1 else None,
            )
    ax.set_xlabel("t [s]")
    ax.set_ylabel("station along the flight [m]")
    ax.set_ylim(stations.min() - 0.4, stations.max() + 0.6)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("The blind stair model: risers found and predicted against the truth")
    _save(fig, None, path, None)
    return True
