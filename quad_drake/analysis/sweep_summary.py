"""The stairs sweep's summary: success rates with their intervals and the falls by cause,
per configuration and step height, and its Markdown table."""

from quad_drake.analysis.stair_model_accuracy import summary_by_touchdowns
from quad_drake.analysis.statistics import wilson_interval
from quad_drake.analysis.sweep_plan import height_key


def ranked(counts: dict) -> dict:
    """counts ({name: count}) most frequent first, ties by name."""
    return dict(sorted(counts.items(), key=lambda item: (-item[1], item[0])))


def summarize(rows) -> dict:
    """{config: {height_key: {success_rate, success_rate_ci95, trials, falls, successes,
    errors, mean_steps_climbed, fall_causes}}}, in the order the rows come. success_rate =
    successes / trials (errored trials count as trials without success; see errors); None
    for no trials; success_rate_ci95 = wilson_interval; fall_causes = {fall_cause: count}
    over the falls (monitoring/fall_monitor.py), ranked; with the blind stair model,
    stair_model_by_front_touchdowns (analysis/stair_model_accuracy.summary_by_touchdowns)."""
    from quad_drake.monitoring.fall_monitor import fall_cause

    summary = {}
    for row in rows:
        cell = summary.setdefault(row["config"], {}).setdefault(
            height_key(row["step_height"]),
            {
                "success_rate": None,
                "success_rate_ci95": None,
                "trials": 0,
                "falls": 0,
                "successes": 0,
                "errors": 0,
                "mean_steps_climbed": None,
                "fall_causes": {},
                "_steps": 0,
            },
        )
        cell["trials"] += 1
        cell["successes"] += bool(row.get("success"))
        cell["falls"] += bool(row.get("fell"))
        cell["errors"] += row.get("error") is not None
        cell["_steps"] += int(row.get("steps_climbed") or 0)
        if row.get("fell"):
            cause = fall_cause(row.get("fall_reason"))
            cell["fall_causes"][cause] = cell["fall_causes"].get(cause, 0) + 1
    runs = {}
    for row in rows:
        if row.get("stair_model"):
            key = (row["config"], height_key(row["step_height"]))
            runs.setdefault(key, []).append(row["stair_model"])
    for (config, height), model_runs in runs.items():
        # The blind stair model's accuracy (analysis/stair_model_accuracy.py).
        summary[config][height]["stair_model_by_front_touchdowns"] = summary_by_touchdowns(
            model_runs
        )
    for cells in summary.values():
        for cell in cells.values():
            cell["fall_causes"] = ranked(cell["fall_causes"])
            steps = cell.pop("_steps")
            if cell["trials"]:
                cell["success_rate"] = cell["successes"] / cell["trials"]
                cell["success_rate_ci95"] = wilson_interval(cell["successes"], cell["trials"])
                cell["mean_steps_climbed"] = steps / cell["trials"]
    return summary


def markdown_table(summary: dict) -> str:
    """The summary as a Markdown table (a row per step height, a column per config), then
    the falls by cause per config over every height."""
    configs = list(summary)
    heights = sorted({h for cells in summary.values() for h in cells}, key=float)
    header = (
        "| step height [m] | "
        + " | ".join(f"{c} success [95 % interval] (falls)" for c in configs)
        + " |"
    )
    lines = [header, "|" + "---|" * (len(configs) + 1)]
    for height in heights:
        cells = []
        for config in configs:
            cell = summary[config].get(height)
            if cell is None:
                cells.append("-")
                continue
            low, high = cell["success_rate_ci95"]
            text = (
                f"{cell['successes']}/{cell['trials']} = {100 * cell['success_rate']:.0f} % "
                f"[{100 * low:.0f}-{100 * high:.0f} %] ({cell['falls']} falls"
            )
            text += f", {cell['errors']} errors)" if cell["errors"] else ")"
            cells.append(text)
        lines.append(f"| {height} | " + " | ".join(cells) + " |")
    # What fell, per config over every height: which leg or body, so that a side or a
    # leg that fails more than the others shows (docs/stairs.md).
    causes = []
    for config in configs:
        counts = {}
        for cell in summary[config].values():
            for cause, count in cell["fall_causes"].items():
                counts[cause] = counts.get(cause, 0) + count
        if counts:
            causes.append(
                f"Falls by cause, {config}: "
                + ", ".join(f"{cause} {count}" for cause, count in ranked(counts).items())
                + "."
            )
    if causes:
        lines += [""] + causes
    return "\n".join(lines) + "\n"
