"""Two sweeps of the same trials, compared trial by trial.

    python apps/sweep_diff.py DIR_A DIR_B [--config-a NAME] [--config-b NAME] [--out FILE.md]

DIR_A and DIR_B are apps/sweep.py outputs over the same plan (same seed, trials and step
heights, so trial k draws the same start, heading, command, friction and mass in both),
for instance one controller variant each through --scenario-text. Per step height it
prints the successes of each, the discordant trials (climbed by A only, by B only), the
exact two-sided McNemar p-value of the difference (a binomial test on the discordant
trials: what decides between the two, since a trial both climb or both fail says nothing
about the change) and the mean difference in steps climbed, B - A.

Why: stairs outcomes are chaotic. Measured here, a change with no effect beyond noise (a
foothold bound, 47/80 against 45/80) flipped 16 of 80 paired trials, 9 one way and 7 the
other, so a difference of a few climbs in 20 or 40 trials is no evidence either way.

--config-a / --config-b: the configuration compared in each sweep (default: the one each
holds, or modified when it holds several). Sweeps of different trials are refused (exit 2).
"""

import argparse
import csv
import math
import sys
from pathlib import Path

from quad_drake.cli import fail

sys.path.insert(0, str(Path(__file__).resolve().parent))
from sweep import TRIAL_FIELDS  # noqa: E402 - the sibling app's CSV columns

# The per-trial draws that must agree for two rows to be the same trial.
PLAN_FIELDS = tuple(field for field in TRIAL_FIELDS
                    if field not in ("config", "step_height", "trial", "mass_applied"))


def mcnemar_exact(only_a: int, only_b: int) -> float:
    """Two-sided exact McNemar p-value: P(a split at least as uneven as only_a : only_b)
    of only_a + only_b fair coin flips (1 when there is no discordant trial)."""
    n = only_a + only_b
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(only_a, only_b) + 1)) / 2.0**n
    return min(1.0, 2.0 * tail)


def read_trials(folder: Path, config, flag: str) -> tuple:
    """(rows of `config` keyed by (step height, trial), the config's name)."""
    path = Path(folder) / "trials.csv"
    try:
        with open(path, newline="") as stream:
            rows = list(csv.DictReader(stream))
    except OSError as error:
        fail(f"{flag}: cannot read {path} ({error.strerror})")
    if not rows or "config" not in rows[0]:
        fail(f"{flag}: {path} is not an apps/sweep.py trials.csv")
    configs = list(dict.fromkeys(row["config"] for row in rows))
    if config is None:
        config = configs[0] if len(configs) == 1 else "modified"
    if config not in configs:
        fail(f"{flag}: {path} has no config {config!r} (it has {', '.join(configs)})")
    return {(round(float(row["step_height"]), 6), int(row["trial"])): row
            for row in rows if row["config"] == config}, config


def compare(rows_a: dict, rows_b: dict) -> list:
    """Per step height: {step_height, trials, successes_a, successes_b, only_a, only_b,
    p_value, mean_steps_difference}. Raises ValueError when the trials differ."""
    if set(rows_a) != set(rows_b):
        raise ValueError(f"the sweeps hold different trials ({len(rows_a)} and {len(rows_b)} "
                         "rows, or other step heights)")
    heights = sorted({height for height, _ in rows_a})
    result = []
    for height in heights:
        keys = sorted(key for key in rows_a if key[0] == height)
        counts = {"successes_a": 0, "successes_b": 0, "only_a": 0, "only_b": 0}
        steps = 0
        for key in keys:
            a, b = rows_a[key], rows_b[key]
            for field in PLAN_FIELDS:
                if not math.isclose(float(a[field]), float(b[field]), rel_tol=0, abs_tol=1e-9):
                    raise ValueError(f"trial {key[1]} at {height:g} m differs in {field} "
                                     f"({a[field]} against {b[field]}): not the same plan")
            success_a, success_b = a["success"] == "True", b["success"] == "True"
            counts["successes_a"] += success_a
            counts["successes_b"] += success_b
            counts["only_a"] += success_a and not success_b
            counts["only_b"] += success_b and not success_a
            steps += int(b["steps_climbed"]) - int(a["steps_climbed"])
        result.append({"step_height": height, "trials": len(keys), **counts,
                       "p_value": mcnemar_exact(counts["only_a"], counts["only_b"]),
                       "mean_steps_difference": steps / len(keys)})
    return result


def _format_p(p_value: float) -> str:
    # Two decimals hide the small p-values that matter ("0.00"); those get two digits.
    return f"{p_value:.2f}" if p_value >= 0.01 else f"{p_value:.1e}"


def markdown(result: list, name_a: str, name_b: str) -> str:
    lines = [f"A = {name_a}", f"B = {name_b}", "",
             "| step height [m] | trials | A climbs | B climbs | A only | B only | "
             "McNemar p | steps B - A |", "|---|---|---|---|---|---|---|---|"]
    for row in result:
        lines.append(f"| {row['step_height']:g} | {row['trials']} | {row['successes_a']} | "
                     f"{row['successes_b']} | {row['only_a']} | {row['only_b']} | "
                     f"{_format_p(row['p_value'])} | {row['mean_steps_difference']:+.2f} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("dir_a", type=Path, help="the first sweep's output directory")
    parser.add_argument("dir_b", type=Path, help="the second sweep's, same trials")
    parser.add_argument("--config-a", default=None, help="configuration compared in DIR_A")
    parser.add_argument("--config-b", default=None, help="configuration compared in DIR_B")
    parser.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    rows_a, config_a = read_trials(args.dir_a, args.config_a, "DIR_A")
    rows_b, config_b = read_trials(args.dir_b, args.config_b, "DIR_B")
    try:
        result = compare(rows_a, rows_b)
    except ValueError as error:
        fail(f"DIR_B: {error}")
    table = markdown(result, f"{args.dir_a} ({config_a})", f"{args.dir_b} ({config_b})")
    print(table, end="")
    if args.out is not None:
        args.out.write_text(table)


if __name__ == "__main__":
    main()
