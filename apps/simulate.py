"""See quad_drake/apps/simulate.py (also the command quad-simulate)."""

from quad_drake.apps.simulate import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
