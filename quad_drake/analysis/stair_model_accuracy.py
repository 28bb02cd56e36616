"""How well the blind stair model knew the flight (F8): after each front-foot touchdown
on the flight, its risers against the true ones.

The model lives in the estimator's frame, which is the frame the controller acts in, so a
riser's error is taken there: the model's station minus the true riser's station moved
by the estimate's own offset from the truth along the flight (the estimator's drift is
reported apart). Errors are absolute [m]; a run gives one row per front touchdown after
the first riser was found, and a sweep the medians of its runs' rows by touchdown count.
"""

import numpy as np

from quad_drake.terrain.stair_model import FLIGHT_RISERS

TOUCHDOWN_COUNTS = (1, 2, 4, 6, 8, 12, 16)
"""The front touchdown counts a sweep summarises."""


def true_risers(terrain, direction) -> tuple[np.ndarray, np.ndarray]:
    """(stations [m] along direction of a !Stairs terrain's risers where they cross y = 0
    of the flight, signed rises [m] in the order the robot meets them)."""
    u = terrain.edges_u()
    yaw = np.radians(terrain.yaw_deg)
    points = np.stack([terrain.start_x + np.cos(yaw) * u, np.sin(yaw) * u], axis=1)
    levels = terrain.levels()
    return points @ np.asarray(direction, dtype=float), np.diff(levels)


def run_rows(times, flight, detected_contact, base_estimate, base_true, terrain) -> list[dict]:
    """One row per front-foot touchdown (FR or FL sensed contact beginning) after the
    model found its first riser: {time, touchdowns, risers_found, riser_x_error_m (mean
    over the risers found), rise_error_m (mean over them), next_riser_x_error_m (the first
    predicted riser, where one is predicted and the flight has it), estimate_drift_m}.
    Inputs are the logs' columns per sample: flight (FLIGHT_SIZE), detected contact (4),
    the estimated and true base positions (3)."""
    flight = np.asarray(flight, dtype=float)
    contact = np.asarray(detected_contact, dtype=float) > 0.5
    fronts = contact[:, :2]
    starts = fronts[1:] & ~fronts[:-1]
    rows = []
    count = 0
    for sample in np.flatnonzero(starts.any(axis=1)) + 1:
        vector = flight[sample]
        found = int(vector[2])
        if found < 1:
            continue
        count += int(starts[sample - 1].sum())
        direction = vector[0:2]
        stations, rises = true_risers(terrain, direction)
        drift = float(direction @ (base_estimate[sample, :2] - base_true[sample, :2]))
        model = vector[7 : 7 + FLIGHT_RISERS]
        heights = vector[7 + FLIGHT_RISERS : 7 + 2 * FLIGHT_RISERS]
        model_rises = np.diff(np.concatenate([[vector[6]], heights]))
        known = min(found, len(stations))
        row = {
            "time": float(times[sample]),
            "touchdowns": count,
            "risers_found": found,
            "riser_x_error_m": float(np.mean(np.abs(model[:known] - stations[:known] - drift))),
            "rise_error_m": float(np.mean(np.abs(model_rises[:known] - rises[:known]))),
            "next_riser_x_error_m": None,
            "estimate_drift_m": drift,
        }
        if found < len(stations) and np.isfinite(model[found]):
            row["next_riser_x_error_m"] = float(abs(model[found] - stations[found] - drift))
        rows.append(row)
    return rows


def summary_by_touchdowns(runs: list[list[dict]]) -> dict:
    """{touchdowns: {runs, riser_x_error_m, rise_error_m, next_riser_x_error_m}}: for
    each of TOUCHDOWN_COUNTS, the median over the runs of their row at that count (the
    first row with at least that many touchdowns), None where no run got there."""
    summary = {}
    for k in TOUCHDOWN_COUNTS:
        rows = []
        for run in runs:
            reached = [row for row in run if row["touchdowns"] >= k]
            if reached:
                rows.append(reached[0])
        summary[str(k)] = {
            "runs": len(rows),
            **{
                key: _median([row[key] for row in rows])
                for key in ("riser_x_error_m", "rise_error_m", "next_riser_x_error_m")
            },
        }
    return summary


def _median(values):
    values = [value for value in values if value is not None]
    return float(np.median(values)) if values else None
