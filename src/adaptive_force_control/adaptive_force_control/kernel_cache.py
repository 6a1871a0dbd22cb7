"""Where the compiled kernels are cached: one folder per state of the sources (no numba import here).

See ``compiled`` for why the folder is keyed by a digest of the sources. This module imports no
numba, so that the install step can ask cheaply whether the cache of these sources is warm:

    python -m adaptive_force_control.kernel_cache --is-warm

exits 0 when ``runners.warm_cache`` has filled the cache of these sources (and built their kernels'
ahead-of-time library, ``library_directory()``), 1 when not.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import time
from importlib.metadata import version
from pathlib import Path

CACHE_VARIABLE = "AFC_NUMBA_CACHE_DIR"
PACKAGE = Path(__file__).resolve().parent


#: the core's lowest layer: every kernel lives in it and imports nothing above it (tests/core/test_architecture.py)
KERNEL_LAYER = (
    "kernel_cache",
    "compiled",
    "small_linalg",
    "series_statistics",
    "models",
    "surfaces",
    "trajectories",
    "sensing",
    "plants",
    "control",
)


def kernel_sources() -> list[Path]:
    """The source files compiled code can depend on: the modules and packages of KERNEL_LAYER."""
    files = []
    for name in KERNEL_LAYER:
        module = PACKAGE / f"{name}.py"
        files.extend([module] if module.is_file() else sorted((PACKAGE / name).rglob("*.py")))
    return files


def sources_digest() -> str:
    """A digest of the kernel layer's source files (path and bytes) and of numba's version.

    An edit above that layer (configuration, runners, ...) cannot change compiled code and keeps the cache.
    """
    digest = hashlib.sha1(version("numba").encode())
    for path in kernel_sources():
        digest.update(str(path.relative_to(PACKAGE)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_root() -> Path:
    """The folder that holds one cache per sources digest (see the module docstring)."""
    if os.environ.get(CACHE_VARIABLE):
        return Path(os.environ[CACHE_VARIABLE])
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "adaptive_force_control" / "numba"


def cache_directory(digest: str | None = None) -> Path:
    """Where the compiled kernels of these sources are cached (``digest``: their sources_digest(), if known)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    return cache_root() / (digest or sources_digest())


#: the folder (under a cache directory) of the kernels' ahead-of-time library, and its manifest's name there
LIBRARY_FOLDER = "library"
LIBRARY_MANIFEST = "manifest.json"


def library_directory(digest: str | None = None) -> Path:
    """Where the kernels' ahead-of-time library of these sources is built (see ``runners.kernel_library``)."""
    return cache_directory(digest) / LIBRARY_FOLDER


def prune_stale_caches(unused_for_days: float = 14.0) -> list[Path]:
    """Remove the caches of other sources' digests under ``cache_root()`` not used for ``unused_for_days``.

    Used means warmed or asked ``is_warm`` (each touches the folder's marker): two checkouts of other
    sources (a yardstick beside the tree) keep their caches while both are in use.
    """
    current = cache_directory()
    root = cache_root()
    if current.parent != root or not root.is_dir():
        return []
    horizon = time.time() - unused_for_days * 86400.0
    stale = [path for path in root.iterdir() if path.is_dir() and path != current and _last_use(path) < horizon]
    for path in stale:
        shutil.rmtree(path, ignore_errors=True)
    return stale


def _last_use(folder: Path) -> float:
    """When the cache in ``folder`` was last warmed or found warm (its marker's mtime, else the folder's)."""
    marker = folder / WARM_MARKER
    return (marker if marker.is_file() else folder).stat().st_mtime


WARM_MARKER = ".warm"


def is_warm() -> bool:
    """Whether the warm-up filled the cache of these sources (its marker is there; a use: touched)."""
    marker = cache_directory() / WARM_MARKER
    if not marker.is_file():
        return False
    marker.touch()
    return True


def mark_warm() -> None:
    """Record that the cache of these sources is warm (the warm-up calls it when it is done)."""
    directory = cache_directory()
    directory.mkdir(parents=True, exist_ok=True)
    (directory / WARM_MARKER).write_text("warmed by adaptive_force_control.runners.warm_cache\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m adaptive_force_control.kernel_cache",
        description="Where the compiled kernels of these sources are cached, and whether that cache is warm.",
    )
    parser.add_argument("--is-warm", action="store_true", help="exit 0 if the cache is warm, 1 if not")
    args = parser.parse_args(argv)
    if args.is_warm:
        return 0 if is_warm() else 1
    print(cache_directory())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
