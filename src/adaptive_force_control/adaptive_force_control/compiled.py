"""How the core's per-sample maths is compiled: one decorator, one on-disk cache.

Every compiled function of the core is a plain Python function decorated with ``kernel``:
numba compiles it on its first call (or loads it from the cache) and that compiled code *is*
the implementation. ``NUMBA_DISABLE_JIT=1`` runs the very same functions interpreted (for
debugging and coverage); there is no separate interpreted copy.

The cache lives in a user cache folder, not beside the sources (an installed package's folder
may be read-only, and two checkouts must not share stale entries):
``$AFC_NUMBA_CACHE_DIR``, else ``$XDG_CACHE_HOME/adaptive_force_control/numba`` (default
``~/.cache/...``). A numba cache dir already set (``NUMBA_CACHE_DIR``) wins over both.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

CACHE_VARIABLE = "AFC_NUMBA_CACHE_DIR"


def cache_directory() -> Path:
    """Where the compiled kernels are cached (see the module docstring)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    if os.environ.get(CACHE_VARIABLE):
        return Path(os.environ[CACHE_VARIABLE])
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "adaptive_force_control" / "numba"


os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_directory()))

import numba  # noqa: E402  (numba reads NUMBA_CACHE_DIR when it is imported)

F = TypeVar("F", bound=Callable)

#: True when NUMBA_DISABLE_JIT=1: the kernels run as the plain Python they are written in
INTERPRETED = bool(numba.config.DISABLE_JIT)


def kernel(function: F) -> F:
    """Compile ``function`` in nopython mode, cached on disk (fastmath off: IEEE results, bit for bit)."""
    return numba.njit(cache=True, nogil=True)(function)
