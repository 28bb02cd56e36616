"""Gaits as in paper section 3.5 (after Carlo et al. 2018): a cycle duration and, per leg, the
offset at which its stance starts and the fraction of the cycle it lasts.

With the gait phase p in [0, 1) (fraction of the cycle elapsed), leg i is at

    u_i = (p - stance_offset_i) mod 1

through its own cycle: in stance while u_i < stance_fraction_i, then in swing until u_i wraps
to 0, the touchdown of its next stance. Stance comes first, as in MIT's OffsetDurationGait.
Every per-leg array in this package is ordered FR, FL, RR, RL.

`leg_schedule` is that rule, vectorised over phases; the gait schedule (schedule.py)
and its horizon prediction (horizon.py) both use it, so they cannot disagree. `early_contact_segment` is
the paper's eq. 9: the stance segment of a leg that touches down before its scheduled
touchdown.
"""

import dataclasses

import numpy as np

from quad_drake.common.compiled import kernel

LEG_NAMES = ("FR", "FL", "RR", "RL")
NUM_LEGS = 4

# Phases within this of a segment boundary count as on it (absorbs the rounding of phases
# accumulated over many ticks, so a tick on a boundary is classified the same way by the
# scheduler's update and by its horizon prediction).
PHASE_TOLERANCE = 1e-9


@dataclasses.dataclass
class Gait:
    """One periodic gait.

    name: library name (or any label).
    cycle_duration [s]: duration of one gait cycle.
    stance_offsets: per leg (FR, FL, RR, RL), the fraction of the cycle, in [0, 1), at which
      the leg's stance starts (its touchdown).
    stance_fractions: per leg, the fraction of the cycle, in (0, 1], the leg is in stance;
      1 means always in stance (no swing).
    """

    name: str
    cycle_duration: float
    stance_offsets: list[float]
    stance_fractions: list[float]

    def validate(self, prefix: str = "controller.gait"):
        if not self.cycle_duration > 0:
            raise ValueError(f"{prefix}.cycle_duration: must be > 0, got {self.cycle_duration}")
        offsets = np.asarray(self.stance_offsets, dtype=float)
        fractions = np.asarray(self.stance_fractions, dtype=float)
        if offsets.shape != (NUM_LEGS,) or fractions.shape != (NUM_LEGS,):
            raise ValueError(
                f"{prefix}: gait '{self.name}' needs 4 stance_offsets and 4 "
                "stance_fractions (FR, FL, RR, RL)"
            )
        if np.any(offsets < 0) or np.any(offsets >= 1):
            raise ValueError(f"{prefix}.stance_offsets: must be in [0, 1), got {list(offsets)}")
        if np.any(fractions <= 0) or np.any(fractions > 1):
            raise ValueError(f"{prefix}.stance_fractions: must be in (0, 1], got {list(fractions)}")

    def stance_durations(self) -> np.ndarray:
        """Per leg [s]: stance_fraction * cycle_duration (the whole cycle for a leg always in
        stance)."""
        return np.asarray(self.stance_fractions, dtype=float) * self.cycle_duration

    def swing_durations(self) -> np.ndarray:
        """Per leg [s]: (1 - stance_fraction) * cycle_duration (0 for a leg always in stance)."""
        return self.cycle_duration - self.stance_durations()


def leg_schedule(phases, stance_offsets, stance_fractions):
    """The planned contact and progress of each leg at gait phases `phases`.

    phases: scalar or array (...,) of gait phases (any real; taken mod 1).
    Returns (contact, swing_progress, stance_progress), each (..., 4), legs FR, FL, RR, RL:
      contact: True in stance.
      swing_progress: in [0, 1] through the current swing, 0 in stance; 0 exactly at lift-off.
      stance_progress: in [0, 1) through the current stance, 0 in swing; 0 exactly at
        touchdown, and always 0 for a leg whose stance fraction is 1 (it never lifts off).
    """
    phases = np.asarray(phases, dtype=float)
    contact, swing_progress, stance_progress = _leg_schedule_rows(
        np.ascontiguousarray(phases.reshape(-1)),
        np.ascontiguousarray(stance_offsets, dtype=float),
        np.ascontiguousarray(stance_fractions, dtype=float),
    )
    shape = phases.shape + (NUM_LEGS,)
    return contact.reshape(shape), swing_progress.reshape(shape), stance_progress.reshape(shape)


@kernel
def _leg_schedule_rows(phases, offsets, fractions):
    """leg_schedule at each of the phases (K): (contact, swing_progress, stance_progress),
    K x 4 each."""
    count = phases.size
    contact = np.empty((count, NUM_LEGS), dtype=np.bool_)
    swing_progress = np.zeros((count, NUM_LEGS))
    stance_progress = np.zeros((count, NUM_LEGS))
    for row in range(count):
        for leg in range(NUM_LEGS):
            fraction = fractions[leg]
            u = np.mod(phases[row] - offsets[leg], 1.0)
            if u > 1.0 - PHASE_TOLERANCE:
                u = 0.0
            always = fraction >= 1.0 - PHASE_TOLERANCE
            stance = always or u < fraction - PHASE_TOLERANCE
            contact[row, leg] = stance
            if always:
                # A leg that never lifts off is mid-stance for good (0.5): consumers that
                # trust a stance leg less near touchdown and lift-off (the estimator)
                # trust it fully.
                stance_progress[row, leg] = 0.5
            elif stance:
                stance_progress[row, leg] = u / fraction
            else:
                swing_fraction = max(1.0 - fraction, PHASE_TOLERANCE)
                swing_progress[row, leg] = min(max((u - fraction) / swing_fraction, 0.0), 1.0)
    return contact, swing_progress, stance_progress


def early_contact_segment(phase, stance_offsets, stance_fractions):
    """Paper eq. 9: the stance segment of a leg that touches down early, at gait phase `phase`
    (in its swing), instead of at its scheduled touchdown stance_offset.

    delta_p = sigma_gait - sigma_feedback, the fraction of the cycle by which the touchdown
    came early: (stance_offset - phase) mod 1, in (0, 1 - stance_fraction] for a leg in swing.
    sigma' = sigma_gait - delta_p (mod 1; = phase: the stance starts now) and
    phi' = phi_gait + delta_p, so the stance still ends at the scheduled lift-off
    sigma' + phi' = sigma_gait + phi_gait.

    phase: scalar gait phase; stance_offsets, stance_fractions: scalars or per-leg arrays (the
    gait's). Returns (stance_offsets', stance_fractions', delta_p), broadcast alike;
    stance_offsets' in [0, 1).
    """
    offsets = np.asarray(stance_offsets, dtype=float)
    fractions = np.asarray(stance_fractions, dtype=float)
    delta = np.mod(offsets - phase, 1.0)
    new_offsets = np.mod(offsets - delta, 1.0)
    new_offsets = np.where(new_offsets >= 1.0, 0.0, new_offsets)  # mod of a tiny negative
    return new_offsets, fractions + delta, delta


# name: (default cycle_duration [s], stance_offsets, stance_fractions), legs FR, FL, RR, RL.
_LIBRARY = {
    # All legs always in stance.
    "stand": (0.3, (0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0)),
    # Diagonal pairs FR+RL and FL+RR, half a cycle apart, no flight or double support:
    # MIT Cheetah's default trot (offsets 0,5,5,0 and durations 5 of 10 segments), 0.3 s for
    # the A1 = 10 MPC steps of 30 ms.
    "trot": (0.3, (0.0, 0.5, 0.5, 0.0), (0.5, 0.5, 0.5, 0.5)),
    # The trot with stance 0.6: two 4-leg double-support windows of 0.1 cycle.
    "walking_trot": (0.3, (0.0, 0.5, 0.5, 0.0), (0.6, 0.6, 0.6, 0.6)),
    # Lateral pairs FR+RR and FL+RL.
    "pace": (0.3, (0.0, 0.5, 0.0, 0.5), (0.5, 0.5, 0.5, 0.5)),
    # Front pair FR+FL and rear pair RR+RL.
    "bound": (0.3, (0.0, 0.0, 0.5, 0.5), (0.5, 0.5, 0.5, 0.5)),
    # Four-beat lateral-sequence walk (the statically most stable one): touchdowns RR, FR,
    # RL, FL a quarter cycle apart (each hind foot followed by the fore foot on its side),
    # stance 0.75 so exactly one leg swings at a time. Default cycle 0.6 s, so its swing
    # (0.15 s) is as long as the trot's.
    "walk": (0.6, (0.25, 0.75, 0.0, 0.5), (0.75, 0.75, 0.75, 0.75)),
}

GAIT_NAMES = tuple(_LIBRARY)


def gait_named(name: str, cycle_duration: float | None = None) -> Gait:
    """The library gait `name` (one of GAIT_NAMES), with `cycle_duration` [s] if given (else
    the library's default: 0.3 s, the walk 0.6 s). Raises ValueError naming
    controller.gait for an unknown name."""
    if name not in _LIBRARY:
        raise ValueError(
            f"controller.gait: unknown gait {name!r} (choose one of {', '.join(GAIT_NAMES)})"
        )
    default_cycle, offsets, fractions = _LIBRARY[name]
    gait = Gait(
        name=name,
        cycle_duration=default_cycle if cycle_duration is None else cycle_duration,
        stance_offsets=list(offsets),
        stance_fractions=list(fractions),
    )
    gait.validate()
    return gait
