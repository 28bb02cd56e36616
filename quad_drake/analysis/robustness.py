"""The robustness matrix (F9, apps/robustness.py): what the robot survives, as survival
rates over push phases.

Each cell is one case (a scenario and the YAML laid over it) run at `phases` start
times spread over one gait cycle of its scenario, so that a push lands in every part of
the stride. The pushes are PUSH_DURATION long in the world frame's y (lateral) or x
(forward), of the impulses [N s] asked for, while trot_flat's robot trots at 0.5 m/s, or
in the middle of the perceptive climb of the 15 cm flight (STAIRS); the other cases (a
payload, a sensor lost or biased, a solver failing, from the trial's phase on, a weak
motor, low friction, rough ground drawn anew for each trial) run the same trot for the
same time. A trial survives when the robot has not fallen SETTLE_TIME after its push
began; a case marked `whole_run` (the loaded climb) runs its scenario to the end and
survives when the run met its goal (the top reached, no fall).
"""

import dataclasses

import numpy as np

from quad_drake.analysis.statistics import wilson_interval

SCENARIO = "trot_flat"
"""The trot the matrix pushes (0.5 m/s on flat ground)."""

FIRST_PUSH = 3.0
"""[s] The earliest push start (the trot is steady by then: it starts at 1.5 s)."""

PUSH_DURATION = 0.1
"""[s] Every push's duration (force = impulse / PUSH_DURATION)."""

SETTLE_TIME = 2.5
"""[s] How long after the push's start the robot must still stand."""

DIRECTIONS = {"lateral": (0.0, 1.0, 0.0), "forward": (1.0, 0.0, 0.0)}
"""The push directions, world frame."""

STAIRS = "stairs_perceptive_15cm"
"""The climb the matrix pushes and loads (the perceptive 15 cm flight, at 0.2 m/s on it)."""

STAIRS_FIRST_PUSH = 6.0
"""[s] The earliest push on the flight (the robot is mid-flight then)."""


@dataclasses.dataclass(frozen=True)
class Case:
    """One row of the matrix: its name, what it varies (impulse [N s] for a push, else
    None), the YAML laid over `scenario` for trial k, whose event starts at t ("{t}" and
    "{k}" in text are replaced by them), the first event's time [s], and whether the trial
    runs the scenario to its end (whole_run) or to SETTLE_TIME after the event."""

    name: str
    impulse: float | None
    direction: str | None = None
    text: str = ""
    scenario: str = SCENARIO
    first_event: float = FIRST_PUSH
    whole_run: bool = False

    def scenario_text(self, start_time: float, trial: int = 0) -> str:
        lines = [] if self.whole_run else [f"duration: {start_time + SETTLE_TIME:.4f}"]
        if self.direction is not None:
            force = np.array(DIRECTIONS[self.direction]) * self.impulse / PUSH_DURATION
            fx, fy, fz = force
            lines.append(
                f"disturbances: [!Push {{start_time: {start_time:.4f}, "
                f"duration: {PUSH_DURATION:g}, force: [{fx:g}, {fy:g}, {fz:g}]}}]"
            )
        if self.text:
            lines.append(self.text.replace("{t}", f"{start_time:.4f}").replace("{k}", str(trial)))
        return "\n".join(lines)


def cases(impulses, stairs_impulses=()) -> list[Case]:
    """The matrix's rows: lateral and forward pushes of each impulse [N s] while trotting,
    and of each stairs impulse mid-climb; a 3 kg payload 5 cm off the trunk's centre,
    trotting and climbing the flight; the FR foot sensor lost for 0.2 s and the IMU for
    0.05 s, the gyroscope biased, the MPC's and the WBIC's solvers failing for 0.15, 0.3
    and 1 s (from the trial's phase); the FR calf motor at half its torque, friction 0.4,
    and rough ground (20 cm cells up to 3 cm high, a new patch per trial)."""
    rows = [
        Case(f"{direction} push {impulse:g} N s", float(impulse), direction)
        for direction in DIRECTIONS
        for impulse in impulses
    ]
    rows += [
        Case(
            f"{direction} push {impulse:g} N s on the stairs",
            float(impulse),
            direction,
            scenario=STAIRS,
            first_event=STAIRS_FIRST_PUSH,
        )
        for direction in DIRECTIONS
        for impulse in stairs_impulses
    ]
    rows.append(
        Case(
            "payload 3 kg, 5 cm off centre",
            None,
            text="disturbances: [!Payload {mass: 3.0, offset: [0.05, 0.0, 0.0]}]",
        )
    )
    rows.append(
        Case(
            "payload 3 kg, 5 cm off centre, climbing (to the top)",
            None,
            text="disturbances: [!Payload {mass: 3.0, offset: [0.05, 0.0, 0.0]}]",
            scenario=STAIRS,
            first_event=STAIRS_FIRST_PUSH,
            whole_run=True,
        )
    )
    rows.append(
        Case(
            "FR foot sensor lost for 0.2 s",
            None,
            text="disturbances: [!SensorDropout {sensor: foot_force, legs: [FR], "
            "start_time: {t}, duration: 0.2}]",
        )
    )
    rows.append(
        Case(
            "IMU lost for 0.05 s",
            None,
            text="disturbances: [!SensorDropout {sensor: imu, start_time: {t}, duration: 0.05}]",
        )
    )
    rows.append(
        Case(
            "gyroscope biased 0.02 rad/s on each axis",
            None,
            text="disturbances: [!SensorBias {sensor: gyroscope, bias: [0.02, 0.02, 0.02]}]",
        )
    )
    rows += [
        Case(
            f"{label} solver failed for {duration:g} s",
            None,
            text=f"disturbances: [!SolverFailure {{component: {component}, start_time: {{t}}, "
            f"duration: {duration:g}}}]",
        )
        for component, label in (("mpc", "MPC"), ("wbic", "WBIC"))
        for duration in (0.15, 0.3, 1.0)
    ]
    rows.append(
        Case(
            "FR calf motor at 50 % torque",
            None,
            text="disturbances: [!MotorWeakness {joints: [FR_calf], torque_fraction: 0.5}]",
        )
    )
    rows.append(Case("friction 0.4", None, text="friction: 0.4"))
    rows.append(
        Case(
            "rough ground, cells up to 3 cm",
            None,
            text="terrain: !Rough {amplitude: 0.03, cell_size: 0.2, seed: {k}}",
        )
    )
    return rows


def push_starts(phases: int, cycle_duration: float, first: float = FIRST_PUSH) -> np.ndarray:
    """The push start times [s]: `phases` spread evenly over one gait cycle from first."""
    return first + cycle_duration * np.arange(phases) / phases


def summarize(results: list[dict]) -> list[dict]:
    """Per case, in the order they first appear: {case, impulse_Ns, direction, trials,
    survived, survival_rate, survival_ci95 (Wilson)}."""
    rows = {}
    for result in results:
        row = rows.setdefault(
            result["case"],
            {
                "case": result["case"],
                "impulse_Ns": result["impulse_Ns"],
                "direction": result["direction"],
                "trials": 0,
                "survived": 0,
            },
        )
        row["trials"] += 1
        row["survived"] += int(result["survived"])
    for row in rows.values():
        row["survival_rate"] = row["survived"] / row["trials"]
        row["survival_ci95"] = list(wilson_interval(row["survived"], row["trials"]))
    return list(rows.values())


def markdown(rows: list[dict]) -> str:
    """The summary as a Markdown table."""
    lines = ["| case | survived [95 % interval] |", "|---|---|"]
    for row in rows:
        low, high = row["survival_ci95"]
        lines.append(
            f"| {row['case']} | {row['survived']}/{row['trials']} = "
            f"{100 * row['survival_rate']:.0f} % [{100 * low:.0f}-{100 * high:.0f} %] |"
        )
    return "\n".join(lines) + "\n"


def run_trial(task: dict) -> dict:
    """Worker: one trial, task {case, impulse_Ns, direction, start_time, scenario,
    scenario_text, whole_run}."""
    from quad_drake.scenario import load_scenario
    from quad_drake.simulation.runner import RunOptions, run_scenario

    scenario = load_scenario(scenario_name=task["scenario"], scenario_text=task["scenario_text"])
    report = run_scenario(scenario, task["scenario"], RunOptions())
    stood = [f for f in report["fallbacks"] if f["component"] == "safe_stand"]
    return {
        **{key: task[key] for key in ("case", "impulse_Ns", "direction", "start_time")},
        "survived": report["success"] if task["whole_run"] else not report["fell"],
        "fall_reason": report["fall_reason"],
        "fall_time_s": report["fall_time_s"],
        "mpc_failures": (report.get("mpc") or {}).get("failures"),
        "safe_stand_time_s": stood[0]["time_s"] if stood else None,
    }


def plot(rows: list[dict], path) -> None:
    """Survival against impulse, one line per push direction, trotting and mid-climb, with
    Wilson intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4))
    for where, suffix, style in (("trotting", "", "-"), ("mid-climb", " on the stairs", "--")):
        for direction in DIRECTIONS:
            points = [
                row
                for row in rows
                if row["direction"] == direction
                and row["case"].endswith("on the stairs") == bool(suffix)
            ]
            if not points:
                continue
            impulse = np.array([row["impulse_Ns"] for row in points])
            rate = np.array([row["survival_rate"] for row in points])
            low = rate - np.array([row["survival_ci95"][0] for row in points])
            high = np.array([row["survival_ci95"][1] for row in points]) - rate
            ax.errorbar(
                impulse,
                100 * rate,
                yerr=100 * np.array([low, high]),
                marker="o",
                linestyle=style,
                capsize=3,
                label=f"{direction} push, {where}",
            )
    ax.set_xlabel(f"impulse [N s] ({PUSH_DURATION:g} s pushes)")
    ax.set_ylabel("survived [%]")
    ax.set_ylim(-5, 105)
    ax.set_title(f"Pushes: trotting at 0.5 m/s ({SCENARIO}) and mid-climb ({STAIRS})", fontsize=9)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
