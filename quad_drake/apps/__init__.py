"""The apps' command lines: each module's main() is one app (python apps/<name>.py, or the
console script quad-<name>); argument parsing, printing and exit codes only."""
