"""quad_drake: receding-horizon control of quadrupeds (Unitree A1, Go1, Go2) in Drake."""

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent.parent / "models"
"""The Drake-ready robot and terrain models (the `quad_drake_models` package)."""

__version__ = "0.1.0"
