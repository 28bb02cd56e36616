"""See quad_drake/apps/sweep_diff.py (also the command quad-sweep-diff)."""

from quad_drake.apps.sweep_diff import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
