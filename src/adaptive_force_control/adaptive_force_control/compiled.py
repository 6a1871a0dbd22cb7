"""How the core's per-sample maths is compiled: one decorator, one on-disk cache.

Every compiled function of the core is a plain Python function decorated with ``kernel``:
numba compiles it on its first call (or loads it from the cache) and that compiled code *is*
the implementation. ``NUMBA_DISABLE_JIT=1`` runs the very same functions interpreted (for
debugging and coverage); there is no separate interpreted copy.

The cache lives in a user cache folder, not beside the sources (an installed package's folder
may be read-only): ``$AFC_NUMBA_CACHE_DIR``, else ``$XDG_CACHE_HOME/adaptive_force_control/numba``
(default ``~/.cache/...``), in a subfolder named by a digest of the package's sources and numba's
version. numba checks only a cached function's own file, while a caller's entry holds its callees'
compiled code: an edit to a callee in another module (or an upgrade) would leave callers running
the old callee. With the digest, any change to the sources starts a fresh cache; the stale
folders are removed by ``prune_stale_caches`` (the warm-up command calls it). A numba cache dir
already set (``NUMBA_CACHE_DIR``) wins over all of this, as it is.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypeVar

from adaptive_force_control.kernel_cache import cache_directory

os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_directory()))

import numba

F = TypeVar("F", bound=Callable)

#: True when NUMBA_DISABLE_JIT=1: the kernels run as the plain Python they are written in
INTERPRETED = bool(numba.config.DISABLE_JIT)


def kernel(function: F) -> F:
    """Compile ``function`` in nopython mode, cached on disk (fastmath off: IEEE results, bit for bit)."""
    return numba.njit(cache=True, nogil=True)(function)
