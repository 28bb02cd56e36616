"""See quad_drake/apps/footfalls.py (also the command quad-footfalls)."""

from quad_drake.apps.footfalls import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
