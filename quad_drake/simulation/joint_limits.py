"""When a joint sat at its position limit during a run (the straight knee on the stairs).

Why: in each stairs fall traced in docs/perception.md, a leg was straight at the knee's
joint limit in the last second or two before the robot fell; a leg there can neither push
its corner of the body up nor reach farther down. Not a cause by itself: the knees of a
successful climb sit at the limit too (docs/perception.md, round 20). The limits come from
the model (RobotModel.joint_lower_limits / joint_upper_limits)."""

import dataclasses

import numpy as np

from quad_drake.robot.model import JOINT_KINDS, LEG_NAMES


@dataclasses.dataclass
class LimitInterval:
    leg: str  # FR, FL, RR, RL
    joint: str  # hip, thigh, calf
    bound: str  # lower or upper
    start: float  # [s], the first sample within the tolerance
    end: float  # [s], the last one

    @property
    def duration(self) -> float:
        return self.end - self.start


def limit_intervals(
    times, joint_positions, lower, upper, *, tolerance: float = 0.01, min_duration: float = 0.0
) -> list:
    """LimitIntervals, sorted by start, over which a joint (joint_positions: N x 12,
    project order FR, FL, RR, RL; hip, thigh, calf) stayed within `tolerance` [rad] of its
    lower or upper limit (12 each) for at least `min_duration` [s]."""
    times = np.asarray(times, dtype=float)
    q = np.asarray(joint_positions, dtype=float).reshape(len(times), 12)
    intervals = []
    for bound, limit in (("lower", np.asarray(lower, float)), ("upper", np.asarray(upper, float))):
        at_limit = np.abs(q - limit) <= tolerance
        for column in range(12):
            # Rising and falling edges of the run of samples at the limit.
            padded = np.concatenate([[False], at_limit[:, column], [False]])
            edges = np.flatnonzero(padded[1:] != padded[:-1])
            for first, after in zip(edges[::2], edges[1::2]):
                start, end = times[first], times[after - 1]
                if end - start >= min_duration:
                    intervals.append(
                        LimitInterval(
                            leg=LEG_NAMES[column // 3],
                            joint=JOINT_KINDS[column % 3],
                            bound=bound,
                            start=float(start),
                            end=float(end),
                        )
                    )
    return sorted(intervals, key=lambda interval: (interval.start, interval.leg))
