"""Controllers: stand (F1); convex MPC, swing, WBIC (F2, F3)."""
