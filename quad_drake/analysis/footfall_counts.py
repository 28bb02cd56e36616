"""Footfalls counted by kind, for the front and the hind feet."""

import collections

from quad_drake.simulation.footfalls import FOOTFALL_KINDS


def footfall_counts(falls) -> dict[str, dict[str, int]]:
    """{"front": {kind: count}, "hind": {...}} of simulation.footfalls.Footfall's, over
    FOOTFALL_KINDS."""
    counts = {group: collections.Counter() for group in ("front", "hind")}
    for fall in falls:
        counts["front" if fall.leg.startswith("F") else "hind"][fall.kind] += 1
    return {
        group: {kind: counter[kind] for kind in FOOTFALL_KINDS} for group, counter in counts.items()
    }
