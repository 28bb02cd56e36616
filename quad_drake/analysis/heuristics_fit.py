"""The pitch/roll velocity heuristics (paper section 3.3) fitted to measured runs: the
drift's least-squares line per experiment, negated into the correction, and its file."""

import dataclasses
import math

from quad_drake.analysis.statistics import fit_line


@dataclasses.dataclass(frozen=True)
class Experiment:
    """One identification experiment: the speed varied, the angle fitted to it and the
    names of the fitted coefficients."""

    axis: str
    """The samples' axis, "x" or "y"."""
    speed: str
    """The desired speed varied, vx or vy [m/s]."""
    angle: str
    """The mean measured angle fitted, pitch or roll [rad]."""
    slope: str
    """The name of the slope's coefficient [rad s/m]."""
    intercept: str
    """The name of the intercept's coefficient [rad]."""


EXPERIMENTS = (
    Experiment(axis="x", speed="vx", angle="pitch", slope="k_vx", intercept="k_ox"),
    Experiment(axis="y", speed="vy", angle="roll", slope="k_vy", intercept="k_oy"),
)
"""The paper's two experiments: along X, then along Y."""


def experiment(axis: str) -> Experiment:
    """The Experiment of an axis ("x" or "y")."""
    return next(item for item in EXPERIMENTS if item.axis == axis)


def identify_heuristics(samples) -> dict:
    """Fits the heuristics to run samples.

    samples: dicts with at least axis ("x" | "y"), speed [m/s] (the desired speed along that
    axis), pitch and roll [rad] (mean measured angles, Drake convention) and fell (bool; a
    sample that fell, or has a non-finite angle, is not used).

    Returns {"heuristics": {k_vx, k_ox, k_vy, k_oy} (the correction: the negated fit; only
    those identified),
    "x": {...}, "y": {...}} where each experiment is {identified, speeds, angles, slope,
    intercept, r_squared, skipped (speeds that fell), reason (when not identified)}."""
    result = {"heuristics": {}}
    for names in EXPERIMENTS:
        mine = [s for s in samples if s["axis"] == names.axis]
        used = [s for s in mine if not s.get("fell", False) and math.isfinite(s[names.angle])]
        used.sort(key=lambda s: s["speed"])
        entry = {
            "angle": names.angle,
            "speeds": [s["speed"] for s in used],
            "angles": [s[names.angle] for s in used],
            "skipped": sorted(s["speed"] for s in mine if s not in used),
            "identified": False,
            "slope": None,
            "intercept": None,
            "r_squared": None,
        }
        if len({s["speed"] for s in used}) < 2:
            entry["reason"] = (
                f"{len(used)} usable {names.speed} run(s); a line needs two distinct speeds"
            )
        else:
            slope, intercept, r_squared = fit_line(entry["speeds"], entry["angles"])
            entry.update(identified=True, slope=slope, intercept=intercept, r_squared=r_squared)
            # The correction cancels the drift (apps/identify_heuristics.py: sign).
            result["heuristics"][names.slope] = -slope
            result["heuristics"][names.intercept] = -intercept
        result[names.axis] = entry
    return result


def paper_comparison(heuristics: dict) -> str:
    """One line: each identified coefficient against the paper's printed A1 value."""
    from quad_drake.planning.pitch_roll_heuristics import PitchRollHeuristics

    paper = PitchRollHeuristics()  # the defaults are the paper's values
    parts = []
    for field in dataclasses.fields(paper):
        ours = heuristics.get(field.name)
        parts.append(
            f"{field.name} {'n/a' if ours is None else f'{ours:+.4f}'} "
            f"(paper {getattr(paper, field.name):+g})"
        )
    return (
        "correction vs the paper's printed values (A1, Raisim; see the sign note in the "
        "module docstring): " + ", ".join(parts)
    )


def heuristics_yaml_text(
    *,
    fit: dict,
    scenario_name: str,
    robot: str,
    vx_speeds,
    vy_speeds,
    skipped,
    command: str,
    controller_note: str,
    plant_note: str = "",
) -> str:
    """The heuristics file: {k_vx, k_ox, k_vy, k_oy} as identify_heuristics fitted them
    (loadable as controller.heuristics), with comments giving R^2, the speeds [m/s], the
    scenario, the robot, the plant (plant_note, when given) and the command that identified
    them."""
    heuristics = fit["heuristics"]
    lines = [
        "# Pitch/roll velocity heuristics (paper section 3.3), identified by",
        f"#   {command}",
        f"# scenario: {scenario_name} (robot: {robot}; {controller_note}), flat ground,",
        "# heuristics and walking plane off during the runs; Drake RollPitchYaw signs",
        "# (pitch > 0 nose down, roll > 0 left side up), angles in rad, speeds in m/s.",
    ]
    if plant_note:
        lines.append(f"# plant: {plant_note} (the drift depends on the contact model)")
    for names, speeds in zip(EXPERIMENTS, (vx_speeds, vy_speeds)):
        entry = fit[names.axis]
        if entry["identified"]:
            lines.append(
                f"# drift {names.angle} = {entry['slope']:+.6g} * {names.speed} "
                f"{entry['intercept']:+.6g} (the correction is its negative): "
                f"R^2 = {entry['r_squared']:.4f} over "
                f"{names.speed} = {', '.join(f'{s:g}' for s in entry['speeds'])}"
            )
        elif speeds:
            lines.append(
                f"# {names.slope}, {names.intercept} not identified: "
                f"{entry['reason']} (they keep the scenario's values)"
            )
    if skipped:
        lines.append(f"# skipped (fell): {', '.join(skipped)}")
    lines.append(f"# {paper_comparison(heuristics)}")
    lines.append("# Loaded as controller.heuristics when controller.pitch_roll_heuristics is on")
    lines.append(
        f"# (controller.heuristics_file: robot = models/{robot}/heuristics.yaml, or "
        "this file's path)."
    )
    lines += [
        f"{key}: {heuristics[key]:.6g}"
        for key in ("k_vx", "k_ox", "k_vy", "k_oy")
        if key in heuristics
    ]
    return "\n".join(lines) + "\n"
