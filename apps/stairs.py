"""See quad_drake/apps/stairs.py (also the command quad-stairs)."""

from quad_drake.apps.stairs import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
