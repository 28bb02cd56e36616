"""Shared by the app tests: load an app's module, run it as a user would."""

import importlib.util
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def load_app(name: str):
    """apps/<name>.py as a module (the apps are scripts, not a package)."""
    spec = importlib.util.spec_from_file_location(name, ROOT / "apps" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_app(name: str, *args, timeout=60):
    """python apps/<name>.py ARGS from the project root, output captured."""
    return subprocess.run([sys.executable, str(ROOT / "apps" / f"{name}.py"), *args],
                          capture_output=True, text=True, cwd=ROOT, timeout=timeout)
