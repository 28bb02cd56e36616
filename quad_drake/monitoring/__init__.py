"""Monitors of a run, on the plant's ground truth (not the controller's): the fall monitor."""
