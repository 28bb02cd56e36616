"""The line a body climbs along a flight of stairs (F8): the stair model's step heights
averaged over one tread, so each riser becomes a ramp one tread long centred on it.

At a station s [m] along the flight's direction d, with risers at s_k rising by r_k and
the tread t, the line's height is H(s) = h_0 + sum_k r_k clip((s - s_k) / t + 1/2, 0, 1)
and its slope H'(s) = sum_k r_k / t over |s - s_k| < t / 2: on a regular flight the slope
rise / tread, flat before the first riser and past the last. The body reference raises
its height along H over the MPC's horizon and gives the MPC the vertical velocity
H'(s) v_along (the paper's reference holds z and sets vz = 0).
"""

import dataclasses

import numpy as np

from quad_drake.terrain.stair_model import FLIGHT_RISERS


@dataclasses.dataclass(frozen=True)
class FlightLine:
    """direction: unit (x, y); stations [m], rises [m] of the risers; tread [m]."""

    direction: np.ndarray
    stations: np.ndarray
    rises: np.ndarray
    tread: float

    def height(self, station) -> np.ndarray:
        """H(s) - h_0 [m] at stations (any shape)."""
        station = np.asarray(station, dtype=float)[..., None]
        ramp = np.clip((station - self.stations) / self.tread + 0.5, 0.0, 1.0)
        return np.sum(self.rises * ramp, axis=-1)

    def slope(self, station) -> np.ndarray:
        """H'(s) [-] at stations (any shape)."""
        station = np.asarray(station, dtype=float)[..., None]
        on_ramp = np.abs(station - self.stations) < 0.5 * self.tread
        return np.sum(np.where(on_ramp, self.rises / self.tread, 0.0), axis=-1)


def flight_line(flight) -> FlightLine | None:
    """The line of the stair model's flight output (StairModel's layout), or None before
    a riser is found."""
    flight = np.asarray(flight, dtype=float)
    if not flight[2] >= 1 or not np.isfinite(flight[5]) or not flight[5] > 0:
        return None
    stations = flight[7 : 7 + FLIGHT_RISERS]
    heights = flight[7 + FLIGHT_RISERS : 7 + 2 * FLIGHT_RISERS]
    known = np.isfinite(stations) & np.isfinite(heights)
    stations, heights = stations[known], heights[known]
    rises = np.diff(np.concatenate([[flight[6]], heights]))
    return FlightLine(
        direction=flight[0:2].copy(), stations=stations, rises=rises, tread=float(flight[5])
    )
