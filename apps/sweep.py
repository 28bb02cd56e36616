"""See quad_drake/apps/sweep.py (also the command quad-sweep)."""

from quad_drake.apps.sweep import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
