"""Two stairs sweeps of the same trials, compared trial by trial: per step height the
successes of each, the discordant trials and the exact McNemar p-value."""

import csv
import math
from pathlib import Path

from quad_drake.analysis.statistics import mcnemar_exact
from quad_drake.analysis.sweep_plan import TRIAL_FIELDS

PLAN_FIELDS = tuple(
    field
    for field in TRIAL_FIELDS
    if field not in ("config", "step_height", "trial", "mass_applied")
)
"""The per-trial draws that must agree for two rows to be the same trial."""


def read_trials(folder: Path, config: str | None) -> tuple[dict, str]:
    """(the rows of `config` in folder/trials.csv keyed by (step height [m], trial), the
    config's name). config None: the one the sweep holds, or modified when it holds
    several. Raises ValueError naming what is wrong."""
    path = Path(folder) / "trials.csv"
    try:
        with open(path, newline="") as stream:
            rows = list(csv.DictReader(stream))
    except OSError as error:
        raise ValueError(f"cannot read {path} ({error.strerror})") from None
    if not rows or "config" not in rows[0]:
        raise ValueError(f"{path} is not an apps/sweep.py trials.csv")
    configs = list(dict.fromkeys(row["config"] for row in rows))
    if config is None:
        config = configs[0] if len(configs) == 1 else "modified"
    if config not in configs:
        raise ValueError(f"{path} has no config {config!r} (it has {', '.join(configs)})")
    return {
        (round(float(row["step_height"]), 6), int(row["trial"])): row
        for row in rows
        if row["config"] == config
    }, config


def _same_draw(a: str, b: str) -> bool:
    """Whether two trials.csv cells hold the same draw: numbers to 1e-9, or ';'-joined
    lists of them (an irregular flight's rises and treads; empty for a regular one, and in
    files written before the columns existed)."""
    values_a = [float(value) for value in a.split(";")] if a else []
    values_b = [float(value) for value in b.split(";")] if b else []
    return len(values_a) == len(values_b) and all(
        math.isclose(x, y, rel_tol=0, abs_tol=1e-9) for x, y in zip(values_a, values_b)
    )


def compare(rows_a: dict, rows_b: dict) -> list[dict]:
    """Per step height: {step_height, trials, successes_a, successes_b, only_a, only_b,
    p_value, mean_steps_difference}. Raises ValueError when the trials differ."""
    if set(rows_a) != set(rows_b):
        raise ValueError(
            f"the sweeps hold different trials ({len(rows_a)} and {len(rows_b)} "
            "rows, or other step heights)"
        )
    heights = sorted({height for height, _ in rows_a})
    result = []
    for height in heights:
        keys = sorted(key for key in rows_a if key[0] == height)
        counts = {"successes_a": 0, "successes_b": 0, "only_a": 0, "only_b": 0}
        steps = 0
        for key in keys:
            a, b = rows_a[key], rows_b[key]
            for field in PLAN_FIELDS:
                if not _same_draw(a.get(field, ""), b.get(field, "")):
                    raise ValueError(
                        f"trial {key[1]} at {height:g} m differs in {field} "
                        f"({a[field]} against {b[field]}): not the same plan"
                    )
            success_a, success_b = a["success"] == "True", b["success"] == "True"
            counts["successes_a"] += success_a
            counts["successes_b"] += success_b
            counts["only_a"] += success_a and not success_b
            counts["only_b"] += success_b and not success_a
            steps += int(b["steps_climbed"]) - int(a["steps_climbed"])
        result.append(
            {
                "step_height": height,
                "trials": len(keys),
                **counts,
                "p_value": mcnemar_exact(counts["only_a"], counts["only_b"]),
                "mean_steps_difference": steps / len(keys),
            }
        )
    return result


def format_p_value(p_value: float) -> str:
    """Two decimals, or two digits below 0.01 (where two decimals would print 0.00)."""
    return f"{p_value:.2f}" if p_value >= 0.01 else f"{p_value:.1e}"


def comparison_markdown(result: list[dict], name_a: str, name_b: str) -> str:
    """compare's result as a Markdown table under the names of A and B."""
    lines = [
        f"A = {name_a}",
        f"B = {name_b}",
        "",
        "| step height [m] | trials | A climbs | B climbs | A only | B only | "
        "McNemar p | steps B - A |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in result:
        lines.append(
            f"| {row['step_height']:g} | {row['trials']} | {row['successes_a']} | "
            f"{row['successes_b']} | {row['only_a']} | {row['only_b']} | "
            f"{format_p_value(row['p_value'])} | "
            f"{row['mean_steps_difference']:+.2f} |"
        )
    return "\n".join(lines) + "\n"
