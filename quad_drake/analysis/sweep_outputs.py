"""The stairs sweep's files: results.json, trials.csv, table.md, success_rate.png, each
with the resolved base scenario next to it, and each trial's own scenario."""

import csv
import json
from pathlib import Path

import numpy as np

from quad_drake.analysis.sweep_plan import TRIAL_FIELDS, height_key
from quad_drake.analysis.sweep_summary import markdown_table

OUTCOME_FIELDS = [
    "success",
    "fell",
    "fall_reason",
    "steps_climbed",
    "sim_time",
    "distance",
    "wall_time",
    "error",
]
"""The columns of a trial's outcome (run_trial's keys; trials.csv's last columns)."""


def trial_file_name(row: dict) -> str:
    """The file name of one trial's resolved scenario in DIR/trials/."""
    return (
        f"{row['config']}_h{height_key(float(row['step_height']))}_t{int(row['trial']):02d}"
        ".scenario.yaml"
    )


def write_trial_scenarios(out: Path, tasks) -> Path:
    """Writes each task's scenario (under the name `trial`) to out/trials/; returns it."""
    from quad_drake.scenario import named_scenario_yaml

    folder = out / "trials"
    folder.mkdir(parents=True, exist_ok=True)
    for task in tasks:
        (folder / trial_file_name(task["row"])).write_text(
            named_scenario_yaml("trial", task["scenario_yaml"])
        )
    return folder


def write_scenario_next_to(path: Path, base, name: str) -> None:
    """Writes the Scenario `base` under `name` to <path's stem>.scenario.yaml."""
    from quad_drake.scenario import dump_scenario

    path.with_name(path.stem + ".scenario.yaml").write_text(dump_scenario(base, name))


def write_outputs(
    out: Path, rows, summary: dict, *, base, name: str, header_lines
) -> dict[str, Path]:
    """Writes results.json, trials.csv, table.md, success_rate.png (+ .scenario.yaml each);
    returns their paths by kind (results, csv, table, plot)."""
    out.mkdir(parents=True, exist_ok=True)
    paths = {
        "results": out / "results.json",
        "csv": out / "trials.csv",
        "table": out / "table.md",
        "plot": out / "success_rate.png",
    }
    paths["results"].write_text(json.dumps(summary, indent=2) + "\n")
    with open(paths["csv"], "w", newline="") as stream:
        writer = csv.DictWriter(
            stream, fieldnames=TRIAL_FIELDS + OUTCOME_FIELDS, extrasaction="ignore"
        )
        writer.writeheader()
        for row in rows:
            writer.writerow(row)
    paths["table"].write_text(
        "\n".join(f"{line}  " for line in header_lines) + "\n\n" + markdown_table(summary)
    )
    steps = base.terrain.num_steps
    write_plot(
        paths["plot"],
        summary,
        title=f"{name}'s robot and controller, {steps}-step flights of each rise",
    )
    for path in paths.values():
        write_scenario_next_to(path, base, name)
    return paths


def write_plot(path: Path, summary: dict, *, title: str) -> None:
    """Writes the success rate vs step height, one line per config with its 95 % Wilson
    intervals as bars, as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(6.0, 4.0))
    styles = [("-", "o", 9), ("--", "s", 6), (":", "^", 5)]
    for index, (config, cells) in enumerate(summary.items()):
        heights = sorted(cells, key=float)
        line, marker, size = styles[index % len(styles)]
        # Distinct styles so equal curves stay visible on top of each other.
        rates = np.array([cells[h]["success_rate"] for h in heights], dtype=float)
        intervals = np.array([cells[h]["success_rate_ci95"] for h in heights], dtype=float)
        # The bars are the 95 % Wilson intervals: how far the rate may be from the measured.
        axes.errorbar(
            [float(h) for h in heights],
            rates,
            yerr=[rates - intervals[:, 0], intervals[:, 1] - rates],
            capsize=3,
            linestyle=line,
            marker=marker,
            markersize=size,
            label=f"{config}",
        )
    trials = sorted({cell["trials"] for cells in summary.values() for cell in cells.values()})
    axes.set_xlabel("step height [m]")
    axes.set_ylabel("success rate")
    axes.set_ylim(-0.05, 1.05)
    axes.grid(True, alpha=0.3)
    axes.legend()
    axes.set_title(
        f"{title}\n{'/'.join(map(str, trials))} trials per point, 95 % intervals", fontsize=9
    )
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
