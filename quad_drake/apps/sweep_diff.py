"""Two sweeps of the same trials, compared trial by trial.

    python apps/sweep_diff.py DIR_A DIR_B [--config-a NAME] [--config-b NAME] [--out FILE.md]

DIR_A and DIR_B are apps/sweep.py outputs over the same plan (same seed, trials and step
heights, so trial k draws the same start, heading, command, friction and mass in both),
for instance one controller variant each through --scenario-text. Per step height it
prints the successes of each, the discordant trials (climbed by A only, by B only), the
exact two-sided McNemar p-value of the difference (a binomial test on the discordant
trials: what decides between the two, since a trial both climb or both fail says nothing
about the change) and the mean difference in steps climbed, B - A.

Why: stairs outcomes are chaotic. A change with no effect beyond noise still flips many
paired trials, some one way and some the other, so a difference of a few climbs between
two sweeps is no evidence either way (measured: docs/perception.md, "How big a difference
must be").

--config-a / --config-b: the configuration compared in each sweep (default: the one each
holds, or modified when it holds several). Sweeps of different trials are refused (exit 2).
"""

import argparse
import sys
from pathlib import Path

from quad_drake.analysis.paired_sweeps import compare, comparison_markdown, read_trials
from quad_drake.cli import fail


def main(argv: list[str] | None = None) -> int:
    """python apps/sweep_diff.py (quad-sweep-diff): 0, or 2 on bad input or other trials."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("dir_a", type=Path, help="the first sweep's output directory")
    parser.add_argument("dir_b", type=Path, help="the second sweep's, same trials")
    parser.add_argument("--config-a", default=None, help="configuration compared in DIR_A")
    parser.add_argument("--config-b", default=None, help="configuration compared in DIR_B")
    parser.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    read = {}
    for flag, folder, config in (
        ("DIR_A", args.dir_a, args.config_a),
        ("DIR_B", args.dir_b, args.config_b),
    ):
        try:
            read[flag] = read_trials(folder, config)
        except ValueError as error:
            fail(f"{flag}: {error}")
    (rows_a, config_a), (rows_b, config_b) = read["DIR_A"], read["DIR_B"]
    try:
        result = compare(rows_a, rows_b)
    except ValueError as error:
        fail(f"DIR_B: {error}")
    table = comparison_markdown(result, f"{args.dir_a} ({config_a})", f"{args.dir_b} ({config_b})")
    print(table, end="")
    if args.out is not None:
        args.out.write_text(table)
    return 0
