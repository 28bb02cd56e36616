"""See quad_drake/apps/teleop.py (also the command quad-teleop)."""

from quad_drake.apps.teleop import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
