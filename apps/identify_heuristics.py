"""See quad_drake/apps/identify_heuristics.py (also the command quad-identify-heuristics)."""

from quad_drake.apps.identify_heuristics import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
