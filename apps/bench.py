"""See quad_drake/apps/bench.py (also the command quad-bench)."""

from quad_drake.apps.bench import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
