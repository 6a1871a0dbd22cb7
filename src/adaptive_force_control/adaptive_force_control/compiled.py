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

import hashlib
import os
import shutil
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path
from typing import TypeVar

CACHE_VARIABLE = "AFC_NUMBA_CACHE_DIR"
PACKAGE = Path(__file__).resolve().parent


def sources_digest() -> str:
    """A digest of every source file of the package (path and bytes) and of numba's version."""
    digest = hashlib.sha1(version("numba").encode())
    for path in sorted(PACKAGE.rglob("*.py")):
        digest.update(str(path.relative_to(PACKAGE)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_root() -> Path:
    """The folder that holds one cache per sources digest (see the module docstring)."""
    if os.environ.get(CACHE_VARIABLE):
        return Path(os.environ[CACHE_VARIABLE])
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "adaptive_force_control" / "numba"


def cache_directory() -> Path:
    """Where the compiled kernels of these sources are cached."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    return cache_root() / sources_digest()


def prune_stale_caches() -> list[Path]:
    """Remove the caches of other sources' digests under ``cache_root()``; the folders removed."""
    current = cache_directory()
    root = cache_root()
    if current.parent != root or not root.is_dir():
        return []
    stale = [path for path in root.iterdir() if path.is_dir() and path != current]
    for path in stale:
        shutil.rmtree(path, ignore_errors=True)
    return stale


os.environ.setdefault("NUMBA_CACHE_DIR", str(cache_directory()))

import numba  # noqa: E402  (numba reads NUMBA_CACHE_DIR when it is imported)

F = TypeVar("F", bound=Callable)

#: True when NUMBA_DISABLE_JIT=1: the kernels run as the plain Python they are written in
INTERPRETED = bool(numba.config.DISABLE_JIT)


def kernel(function: F) -> F:
    """Compile ``function`` in nopython mode, cached on disk (fastmath off: IEEE results, bit for bit)."""
    return numba.njit(cache=True, nogil=True)(function)
