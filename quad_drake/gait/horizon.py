"""The contact table over the MPC horizon: the gait scheduler's contact predicted at the
ticks ScheduleSpec.table_ticks after the state's tick (GaitScheduler's contact_table port).

The prediction is exactly what stepping schedule.advance tick by tick would give,
including a pending switch (start_time or a gait_command), with the command held as it is
and no further early touchdown (schedule.py's docstring gives the rules). Pure functions of
the state vector; they never modify their arguments.
"""

import numpy as np

from quad_drake.gait.gaits import NUM_LEGS, leg_schedule
from quad_drake.gait.schedule import (
    ACTIVE,
    EARLY,
    FRACTIONS,
    HELD,
    OFFSETS,
    PENDING,
    PHASE,
    TIME,
    WAITED,
    ScheduleSpec,
    advance,
    legs,
    phase_rate,
    switch_allowed,
)


def contact_table(spec: ScheduleSpec, x) -> np.ndarray:
    """The contact_table output (horizon_steps x 4): predict_contacts, with row 0 the
    contact now (a leg reaching for a late contact gets no force now; the rows after assume
    it finds the ground, and the MPC re-plans when it does)."""
    rows = predict_contacts(spec, x)
    rows[0] = legs(x)[0]
    return rows


def in_transition(x) -> bool:
    """A switch pending, or a leg held, in an early-contact stance or after a postponed
    lift-off: the state has an event ahead that the closed form cannot see."""
    return (
        int(x[PENDING]) != int(x[ACTIVE])
        or bool(np.any(x[HELD] > 0.5))
        or bool(np.any(x[EARLY] > 0.5))
        or bool(np.any(x[WAITED] > 0.5))
    )


def predict_contacts(spec: ScheduleSpec, x) -> np.ndarray:
    """Contact at the ticks spec.table_ticks after x's tick (horizon_steps x 4).

    Exactly what stepping `advance` tick by tick would give (the command held, no new
    early touchdown): between events (a switch, the release of a held leg, the lift-off
    of an early-contact leg) only the phase and time move, so the rows there are
    evaluated in closed form and each event tick by `advance` itself."""
    period = spec.params.period
    x = np.array(x, dtype=float)
    pending = int(x[PENDING])
    targets = np.asarray(spec.table_ticks)
    last = int(targets[-1])
    rows = np.zeros((len(targets), NUM_LEGS))
    tick = row = 0
    while row < len(targets):
        event = last + 1
        if in_transition(x):
            event = tick + _ticks_to_event(spec, x, last - tick)
        # The rows before the event see x with only its phase moved.
        end = int(np.searchsorted(targets, event))
        if end > row:
            phases = x[PHASE] + (targets[row:end] - tick) * period * phase_rate(x)
            nominal = leg_schedule(phases, x[OFFSETS], x[FRACTIONS])[0]
            rows[row:end] = nominal | (x[HELD] > 0.5)
            row = end
        if row < len(targets):
            x = _coast(x, event - 1 - tick, period)
            x = advance(spec, x, x[TIME] + period, pending)
            tick = event
    return rows


def _coast(x, steps: int, period: float) -> np.ndarray:
    """x advanced by `steps` ticks in which nothing but phase and time change."""
    x = np.array(x, dtype=float)
    if steps > 0:
        x[PHASE] = np.mod(x[PHASE] + steps * period * phase_rate(x), 1.0)
        x[TIME] += steps * period
    return x


def _ticks_to_event(spec: ScheduleSpec, x, max_steps: int) -> int:
    """The first k in 1..max_steps at which `advance` would release a held leg, restore
    an early-contact leg's gait values (at its lift-off) or a postponed one's (at its
    touchdown), or switch the gait (the command held);
    max_steps + 1 if none."""
    period = spec.params.period
    k = np.arange(max_steps + 1)
    phases = x[PHASE] + k * period * phase_rate(x)
    nominal = leg_schedule(phases, x[OFFSETS], x[FRACTIONS])[0]
    held = x[HELD] > 0.5
    events = np.any((held | (x[EARLY] > 0.5)) & nominal[:-1] & ~nominal[1:], axis=1)
    events |= np.any((x[WAITED] > 0.5) & ~nominal[:-1] & nominal[1:], axis=1)
    if int(x[PENDING]) != int(x[ACTIVE]):
        effective = nominal | held
        completes = np.all(effective[:-1] | effective[1:], axis=1)
        events |= completes & switch_allowed(spec.params, x[TIME] + k[1:] * period)
    first = np.flatnonzero(events)
    return int(first[0]) + 1 if first.size else max_steps + 1
