"""See quad_drake/apps/robustness.py (also the command quad-robustness)."""

from quad_drake.apps.robustness import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
