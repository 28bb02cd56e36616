"""Shared utilities: typed config loading with clear errors, callback timing."""
