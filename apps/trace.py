"""See quad_drake/apps/trace.py (also the command quad-trace)."""

from quad_drake.apps.trace import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
