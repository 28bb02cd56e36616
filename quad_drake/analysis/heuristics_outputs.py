"""The heuristics identification's outputs: the table of runs it prints, and the YAML of the
fitted coefficients with the JSON of every run's numbers it writes."""

import json
import math
from pathlib import Path

from quad_drake.analysis.heuristics_runs import json_clean


def _format(value, digits=4):
    return (
        "n/a"
        if value is None or (isinstance(value, float) and not math.isfinite(value))
        else f"{value:+.{digits}f}"
    )


def print_table(runs: dict, vx_speeds, vy_speeds) -> None:
    """Prints one row per run of each experiment: its mean angle, spread, reference and
    measured speed, and whether it fell."""
    print(
        f"{'experiment':<10} {'speed [m/s]':>11} {'mean angle [rad]':>17} {'std':>7} "
        f"{'ref':>8} {'measured v':>10} {'n':>5}  status"
    )
    for axis, speeds, angle, measured in (
        ("x", vx_speeds, "pitch", "measured_vx"),
        ("y", vy_speeds, "roll", "measured_vy"),
    ):
        for speed in speeds:
            run = runs[(speed, 0.0) if axis == "x" else (0.0, speed)]
            status = (
                f"FELL at {run['fall_time_s']:.2f} s ({run['fall_reason']}), skipped"
                if run["fell"]
                else "ok"
            )
            print(
                f"{axis + ' ' + angle:<10} {speed:>11.3f} {_format(run[angle], 5):>17} "
                f"{run[angle + '_std']:>7.4f} {_format(run['reference_' + angle], 3):>8} "
                f"{_format(run[measured], 3):>10} {run['n']:>5}  {status}"
            )


def write_outputs(*, out: Path, samples_path: Path, yaml_text: str, samples_record: dict) -> None:
    """Writes the heuristics YAML to `out` and the runs' record to `samples_path` (JSON,
    non-finite numbers as null), making their folders."""
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(yaml_text)
    samples_path.parent.mkdir(parents=True, exist_ok=True)
    samples_path.write_text(json.dumps(json_clean(samples_record), indent=2) + "\n")
