"""Where the compiled kernels are cached: one folder per state of the sources (no numba import here).

See ``compiled`` for why the folder is keyed by a digest of the sources. This module imports no
numba, so that the install step can ask cheaply whether the cache of these sources is warm:

    python -m adaptive_force_control.kernel_cache --is-warm

exits 0 when ``runners.warm_cache`` has filled the cache of these sources, 1 when not.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
from importlib.metadata import version
from pathlib import Path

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


WARM_MARKER = ".warm"


def is_warm() -> bool:
    """Whether the warm-up filled the cache of these sources (its marker is there)."""
    return (cache_directory() / WARM_MARKER).is_file()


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
