"""How the core's per-sample maths is compiled: one decorator, one on-disk cache.

Every compiled function of the core is a plain Python function decorated with ``kernel``:
numba compiles it on its first call (or loads it from the cache) and that compiled code *is*
the implementation. ``NUMBA_DISABLE_JIT=1`` runs the very same functions interpreted (for
debugging and coverage); there is no separate interpreted copy.

The cache lives in a user cache folder, not beside the sources (an installed package's folder
may be read-only, and two checkouts must not share stale entries):
``$AFC_NUMBA_CACHE_DIR``, else ``$XDG_CACHE_HOME/adaptive_force_control/numba`` (default
``~/.cache/...``). A numba cache dir already set (``NUMBA_CACHE_DIR``) wins over both.

Inside it a kernel's entries are found by its module's name and its source file's contents, not
by the file's path (numba's default): the checkout and the copy of it that colcon installs for
the ROS nodes then share one warm cache, and two checkouts with different sources never evict
each other's entries.
"""

from __future__ import annotations

import hashlib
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
from numba.core import caching, config  # noqa: E402

#: the package whose kernels PackageCacheLocator places
PACKAGE = __name__.split(".")[0]


class PackageCacheLocator(caching.UserProvidedCacheLocator):
    """numba's cache locator for this package's kernels: <cache dir>/<module's package path>/<source hash>."""

    def __init__(self, py_func: Callable, py_file: str):
        super().__init__(py_func, py_file)
        with open(py_file, "rb") as source:
            digest = hashlib.sha256(source.read()).hexdigest()[:16]
        package_path = py_func.__module__.split(".")[:-1]
        self._cache_path = os.path.join(config.CACHE_DIR, *package_path, f"{Path(py_file).stem}-{digest}")

    @classmethod
    def from_function(cls, py_func: Callable, py_file: str) -> PackageCacheLocator | None:
        if not py_func.__module__.startswith(f"{PACKAGE}."):
            return None
        return super().from_function(py_func, py_file)


if PackageCacheLocator not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes.insert(0, PackageCacheLocator)

F = TypeVar("F", bound=Callable)

#: True when NUMBA_DISABLE_JIT=1: the kernels run as the plain Python they are written in
INTERPRETED = bool(numba.config.DISABLE_JIT)


def kernel(function: F) -> F:
    """Compile ``function`` in nopython mode, cached on disk (fastmath off: IEEE results, bit for bit)."""
    return numba.njit(cache=True, nogil=True)(function)
