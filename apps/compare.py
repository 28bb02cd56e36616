"""See quad_drake/apps/compare.py (also the command quad-compare)."""

from quad_drake.apps.compare import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
