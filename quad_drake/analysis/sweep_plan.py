"""The stairs sweep's plan: its configurations, each trial's random draws, and the
Scenario of each trial (apps/sweep.py's module doc describes them)."""

import dataclasses

import numpy as np

MODIFICATION_KEYS = (
    "early_contact",
    "walking_plane",
    "pitch_roll_heuristics",
    "global_height_heuristic",
)
"""The paper's modifications: every one false in the baseline configuration."""

CONFIGURATION_NAMES = ("baseline", "modified", "perceptive")
"""The sweep's configurations, in the order they are listed."""

DEFAULT_STAIRS_DURATION = 15.0
"""Simulated time of a trial [s] whose scenario is not already a locomotion scenario."""

TRIAL_FIELDS = [
    "config",
    "step_height",
    "trial",
    "trial_seed",
    "start_dx",
    "start_dy",
    "yaw_offset_deg",
    "vx",
    "friction",
    "mass_factor",
    "mass_applied",
    "rises",
    "treads",
]
"""The columns of a trial's plan (trial_plan's keys; trials.csv's first columns)."""


@dataclasses.dataclass(frozen=True)
class TrialRandomization:
    """The ranges of a trial's uniform draws, around the scenario's own values."""

    start_offset: float = 0.05
    """Half-width of the start's x and of its y offset [m]."""
    yaw_offset: float = 5.0
    """Half-width of the heading's offset [deg]."""
    forward_speed: tuple[float, float] = (0.2, 0.4)
    """The commanded forward speed vx [m/s], low and high."""
    friction: tuple[float, float] = (0.6, 1.0)
    """The plant's friction coefficient, low and high."""
    mass_fraction: float = 0.10
    """Half-width of the plant mass factor's offset from 1."""
    rise_offset: float = 0.02
    """Irregular flights: half-width of each rise's offset from the step height [m]."""
    treads: tuple[float, float] = (0.26, 0.32)
    """Irregular flights: each tread [m], low and high."""


def configuration_keys(configuration: str) -> dict[str, bool]:
    """The controller keys that a configuration (CONFIGURATION_NAMES) sets over the
    scenario's: baseline turns every modification off, modified keeps the scenario's
    controller, perceptive is modified with perception on."""
    if configuration == "baseline":
        return {**{key: False for key in MODIFICATION_KEYS}, "baseline": True}
    if configuration == "modified":
        return {"baseline": False}
    if configuration == "perceptive":
        return {"baseline": False, "perception": True}
    raise ValueError(
        f"unknown sweep configuration {configuration!r} (known: {', '.join(CONFIGURATION_NAMES)})"
    )


def required_keys(configuration: str) -> tuple[str, ...]:
    """The controller keys a configuration cannot do without (it is refused where the
    ControllerConfig lacks them)."""
    return ("perception",) if configuration == "perceptive" else ()


def controller_keys(configuration: str, controller) -> dict[str, bool]:
    """configuration_keys, restricted to the keys the given ControllerConfig has."""
    names = {field.name for field in dataclasses.fields(controller)}
    return {key: value for key, value in configuration_keys(configuration).items() if key in names}


def height_key(height: float) -> str:
    """'0.10' for 0.1, '0.125' for 0.125: a step height [m] as results.json names it."""
    text = f"{height:.2f}"
    return text if abs(float(text) - height) < 1e-9 else f"{height:g}"


def trial_plan(
    *,
    seed: int,
    trials: int,
    step_heights,
    configs,
    irregular_steps: int = 0,
    randomization: TrialRandomization = TrialRandomization(),
) -> list[dict]:
    """Every trial of the sweep, in order (config, height, trial).

    The random draws depend only on (seed, step height, trial index), not on the config:
    trial k at height h is the same start, heading, command and friction for every config.
    irregular_steps > 0: each trial's flight of that many risers also gets its own rises
    (the step height +- rise_offset) and treads (within `treads`), drawn after the rest, so
    the other draws are those of the regular plan.
    Returns dicts with TRIAL_FIELDS (mass_applied: the factor is the plant_mass_scale;
    rises, treads: ';'-joined [m], empty for a regular flight)."""
    rows = []
    offset, yaw = randomization.start_offset, randomization.yaw_offset
    mass_fraction = randomization.mass_fraction
    for config in configs:
        for height in step_heights:
            for trial in range(int(trials)):
                sequence = np.random.SeedSequence(
                    int(seed), spawn_key=(int(round(float(height) * 1e4)), trial)
                )
                generator = np.random.default_rng(sequence)
                rows.append(
                    {
                        "config": config,
                        "step_height": float(height),
                        "trial": trial,
                        "trial_seed": int(generator.integers(0, 2**31 - 1)),
                        "start_dx": float(generator.uniform(-offset, offset)),
                        "start_dy": float(generator.uniform(-offset, offset)),
                        "yaw_offset_deg": float(generator.uniform(-yaw, yaw)),
                        "vx": float(generator.uniform(*randomization.forward_speed)),
                        "friction": float(generator.uniform(*randomization.friction)),
                        "mass_factor": float(
                            1.0 + generator.uniform(-mass_fraction, mass_fraction)
                        ),
                        "mass_applied": True,
                        "rises": "",
                        "treads": "",
                    }
                )
                if irregular_steps > 0:
                    rises = float(height) + generator.uniform(
                        -randomization.rise_offset, randomization.rise_offset, irregular_steps
                    )
                    treads = generator.uniform(*randomization.treads, irregular_steps - 1)
                    rows[-1]["rises"] = ";".join(f"{rise:.4f}" for rise in rises)
                    rows[-1]["treads"] = ";".join(f"{tread:.4f}" for tread in treads)
    return rows


def prepare_base(scenario, *, duration: float | None = None):
    """The sweep's base Scenario: the locomotion controller, a !ConstantVelocity command
    (vy = wz = 0), stop_on_fall, and the duration [s] (None: the scenario's when it already
    is a locomotion !ConstantVelocity scenario, else DEFAULT_STAIRS_DURATION). Pure."""
    from quad_drake.planning.commands import ConstantVelocity

    forced_locomotion = scenario.controller.mode != "locomotion"
    command = scenario.command
    if not isinstance(command, ConstantVelocity):
        command = ConstantVelocity(vx=0.3, vy=0.0, wz=0.0, start_time=1.0)
    else:
        command = dataclasses.replace(command, vy=0.0, wz=0.0)
    if duration is None:
        duration = (
            scenario.duration
            if not forced_locomotion and isinstance(scenario.command, ConstantVelocity)
            else DEFAULT_STAIRS_DURATION
        )
    controller = dataclasses.replace(scenario.controller, mode="locomotion")
    return dataclasses.replace(
        scenario,
        controller=controller,
        command=command,
        duration=float(duration),
        stop_on_fall=True,
    )


def trial_scenario(row: dict, base):
    """The Scenario of one trial (a row of trial_plan) over a base Scenario."""
    base = prepare_base(base, duration=base.duration)
    controller = dataclasses.replace(
        base.controller, **controller_keys(row["config"], base.controller)
    )
    terrain = dataclasses.replace(
        base.terrain,
        step_height=float(row["step_height"]),
        step_heights=[float(rise) for rise in row["rises"].split(";")] if row["rises"] else [],
        step_depths=[float(tread) for tread in row["treads"].split(";")] if row["treads"] else [],
    )
    initial = dataclasses.replace(
        base.initial_state,
        x=base.initial_state.x + row["start_dx"],
        y=base.initial_state.y + row["start_dy"],
        yaw_deg=base.initial_state.yaw_deg + row["yaw_offset_deg"],
    )
    command = dataclasses.replace(base.command, vx=float(row["vx"]), vy=0.0, wz=0.0)
    return dataclasses.replace(
        base,
        controller=controller,
        terrain=terrain,
        initial_state=initial,
        command=command,
        friction=float(row["friction"]),
        seed=int(row["trial_seed"]),
        plant_mass_scale=float(row["mass_factor"]),
    )


def trial_scenario_text(row: dict, base_yaml: str) -> str:
    """The YAML (dump_typed) of one trial's Scenario; base_yaml is dump_typed of the base
    Scenario (prepared or not). Loadable with load_typed, or as --scenario-text."""
    from quad_drake.common.config_loading import dump_typed, load_typed
    from quad_drake.scenario import Scenario

    base = load_typed(schema=Scenario, data=base_yaml)
    return dump_typed(trial_scenario(row, base))
