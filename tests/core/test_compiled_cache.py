"""The compiled kernels' on-disk cache: one folder per state of the sources, stale ones pruned."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from adaptive_force_control import compiled, kernel_cache


@pytest.fixture
def sources(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A stand-in package of two modules, the cache root in tmp_path, no numba cache dir given."""
    package = tmp_path / "package"
    (package / "models").mkdir(parents=True)
    (package / "runners").mkdir()
    (package / "compiled.py").write_text("x = 1\n")
    (package / "models" / "kernels.py").write_text("y = 2\n")
    (package / "runners" / "cli.py").write_text("z = 3\n")
    monkeypatch.setattr(kernel_cache, "PACKAGE", package)
    monkeypatch.setenv(kernel_cache.CACHE_VARIABLE, str(tmp_path / "cache"))
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    return package


def test_an_edit_to_any_module_gives_a_new_cache_folder(sources: Path):
    before = kernel_cache.cache_directory()
    assert kernel_cache.cache_directory(kernel_cache.sources_digest()) == before
    (sources / "models" / "kernels.py").write_text("y = 3\n")
    after = kernel_cache.cache_directory()
    assert after != before and after.parent == before.parent == kernel_cache.cache_root()
    (sources / "models" / "kernels.py").write_text("y = 2\n")
    assert kernel_cache.cache_directory() == before


def test_an_edit_above_the_kernel_layer_keeps_the_cache(sources: Path):
    before = kernel_cache.cache_directory()
    (sources / "runners" / "cli.py").write_text("z = 4\n")
    assert kernel_cache.cache_directory() == before


def test_the_digest_covers_every_module_that_defines_a_kernel():
    """Kernels live in the lowest layer, which imports nothing above it (test_architecture takes KERNEL_LAYER as its
    lowest layer): its sources are all that compiled code reads."""
    covered = set(kernel_cache.kernel_sources())
    defining = {path for path in kernel_cache.PACKAGE.rglob("*.py") if "@kernel" in path.read_text()}
    assert defining and defining <= covered


def test_a_moved_module_gives_a_new_cache_folder(sources: Path):
    before = kernel_cache.cache_directory()
    (sources / "models" / "kernels.py").rename(sources / "models" / "other.py")
    assert kernel_cache.cache_directory() != before


def test_pruning_removes_only_the_other_sources_caches_unused_for_a_while(sources: Path):
    current = compiled_folder_with_entry(kernel_cache.cache_directory(), "kept")
    old, recent, unmarked = (kernel_cache.cache_root() / name for name in ("0123456789abcdef", "fedcba98", "aa"))
    for path in (old, recent, unmarked):
        compiled_folder_with_entry(path, "other")
    for path in (old, recent):
        (path / kernel_cache.WARM_MARKER).write_text("")
    month_ago = time.time() - 30 * 86400.0
    os.utime(old / kernel_cache.WARM_MARKER, (month_ago, month_ago))
    os.utime(unmarked, (month_ago, month_ago))
    os.utime(current, (month_ago, month_ago))
    assert sorted(kernel_cache.prune_stale_caches()) == sorted([old, unmarked])
    assert sorted(path.name for path in kernel_cache.cache_root().iterdir()) == sorted([current.name, recent.name])
    assert (current / "entry.nbi").read_text() == "kept"


def test_asking_whether_the_cache_is_warm_counts_as_a_use(sources: Path):
    kernel_cache.mark_warm()
    marker = kernel_cache.cache_directory() / kernel_cache.WARM_MARKER
    month_ago = time.time() - 30 * 86400.0
    os.utime(marker, (month_ago, month_ago))
    assert kernel_cache.is_warm()
    assert marker.stat().st_mtime > time.time() - 60.0


def compiled_folder_with_entry(path: Path, text: str) -> Path:
    path.mkdir(parents=True)
    (path / "entry.nbi").write_text(text)
    return path


def test_a_numba_cache_dir_of_ones_own_is_used_as_it_is_and_never_pruned(
    sources: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    own = tmp_path / "own"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(own))
    assert kernel_cache.cache_directory() == own
    (kernel_cache.cache_root() / "0123456789abcdef").mkdir(parents=True)
    assert kernel_cache.prune_stale_caches() == []


def test_this_process_caches_in_the_folder_of_its_own_sources():
    """numba, once the package starts it (at import, or when a kernel outside the library is called),
    caches in the folder of these sources."""
    numba = compiled.numba_compiler()

    assert Path(numba.config.CACHE_DIR) == kernel_cache.cache_directory()
    assert compiled.INTERPRETED is bool(numba.config.DISABLE_JIT)


def test_the_cache_is_warm_once_marked_and_cold_again_after_an_edit(sources: Path):
    assert not kernel_cache.is_warm()
    kernel_cache.mark_warm()
    assert kernel_cache.is_warm()
    assert kernel_cache.main(["--is-warm"]) == 0
    (sources / "compiled.py").write_text("x = 2\n")
    assert not kernel_cache.is_warm()
    assert kernel_cache.main(["--is-warm"]) == 1


def test_kernels_are_cached_in_the_folder_even_when_numba_was_imported_first(tmp_path: Path):
    """A program that imports numba before the package (numba then read no cache folder) caches a kernel in
    the package's folder all the same, never beside the sources."""
    script = (
        "import numba, numpy\n"
        "from adaptive_force_control import small_linalg\n"
        "small_linalg.inverse(numpy.eye(2))\n"
        "print(numba.config.CACHE_DIR)\n"
    )
    environment = {key: value for key, value in os.environ.items() if key != "NUMBA_CACHE_DIR"}
    environment[kernel_cache.CACHE_VARIABLE] = str(tmp_path)
    printed = subprocess.run(
        [sys.executable, "-c", script], env=environment, capture_output=True, text=True, check=True
    ).stdout
    folder = Path(printed.strip())
    assert folder.parent == tmp_path
    assert any(folder.rglob("*.nbi")), "no cache entry written in the package's cache folder"
