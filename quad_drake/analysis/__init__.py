"""The apps' library code: the stairs sweep (its plan, trials, summary and files), the
paired comparison of two sweeps, the pitch/roll heuristics identification, the paper's
figures of apps/compare.py, the benchmarks, and the statistics they share."""
