"""How the core's per-sample maths is compiled: one decorator, one on-disk cache.

Every compiled function of the core is a plain Python function decorated with ``kernel``:
numba compiles it on its first call (or loads it from the cache) and that compiled code *is*
the implementation. ``NUMBA_DISABLE_JIT=1`` runs the very same functions interpreted (for
debugging and coverage); there is no separate interpreted copy.

The cache lives in a user cache folder (``kernel_cache``), one folder per digest of the package's
sources. Inside it a kernel's entries are found by its module's name, not by its file's path
(numba's default), and are valid for the sources' digest, not for the file's modification time:
- the checkout and the copy of it that colcon installs for the ROS nodes share one warm cache;
- numba would check only a cached function's own file, while a caller's entry holds its callees'
  compiled code: with the digest, an edit to any module (or an upgrade) starts a fresh cache
  instead of leaving callers running an edited callee's old code.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypeVar

from adaptive_force_control import kernel_cache

#: the state of the sources every cache entry of this process is valid for
SOURCES_DIGEST = kernel_cache.sources_digest()

os.environ.setdefault("NUMBA_CACHE_DIR", str(kernel_cache.cache_directory(SOURCES_DIGEST)))

import numba  # noqa: E402  (numba reads NUMBA_CACHE_DIR when it is imported: after the line above)
from numba.core import caching, config  # noqa: E402

if not config.CACHE_DIR:  # numba was imported before this module: it read no cache folder then
    config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]

#: the package whose kernels PackageCacheLocator places
PACKAGE = __name__.split(".")[0]


class PackageCacheLocator(caching.UserProvidedCacheLocator):
    """numba's cache locator for this package's kernels: <cache dir>/<module path>, valid for SOURCES_DIGEST."""

    def __init__(self, py_func: Callable, py_file: str):
        super().__init__(py_func, py_file)
        self._cache_path = os.path.join(config.CACHE_DIR, *py_func.__module__.split("."))

    def get_source_stamp(self) -> str:
        return SOURCES_DIGEST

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
