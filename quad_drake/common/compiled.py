"""Compiled kernels: numba's nopython JIT, its machine code cached on disk outside the
package (NUMBA_CACHE_DIR, default ~/.cache/quad_drake/numba, or under XDG_CACHE_HOME), so
only the first run after an install pays the compile."""

import os
from pathlib import Path


def _cache_directory() -> Path:
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "quad_drake/numba"


# numba reads its cache directory when it is first imported.
os.environ.setdefault("NUMBA_CACHE_DIR", str(_cache_directory()))

import numba  # noqa: E402


def kernel(function):
    """function compiled by numba in nopython mode (cached; errors, not object-mode
    fallbacks, on unsupported code)."""
    return numba.njit(cache=True, nogil=True, error_model="numpy")(function)
