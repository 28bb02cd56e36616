"""Shared by the app tests: run an app as a user would."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def run_app(name: str, *args, timeout=60):
    """python apps/<name>.py ARGS from the project root, output captured."""
    return subprocess.run(
        [sys.executable, str(ROOT / "apps" / f"{name}.py"), *args],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=timeout,
    )
