"""Meshcat: the browser view, replays and (later) overlays."""
