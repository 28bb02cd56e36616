"""See quad_drake/apps/export_diagram.py (also the command quad-export-diagram)."""

from quad_drake.apps.export_diagram import main

if __name__ == "__main__":  # not in the 'spawn' workers, which import this file
    raise SystemExit(main())
