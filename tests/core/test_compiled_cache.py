"""The compiled kernels' on-disk cache: one folder per state of the sources, stale ones pruned."""

from __future__ import annotations

from pathlib import Path

import pytest

from adaptive_force_control import compiled, kernel_cache


@pytest.fixture
def sources(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A stand-in package of two modules, the cache root in tmp_path, no numba cache dir given."""
    package = tmp_path / "package"
    (package / "models").mkdir(parents=True)
    (package / "compiled.py").write_text("x = 1\n")
    (package / "models" / "kernels.py").write_text("y = 2\n")
    monkeypatch.setattr(kernel_cache, "PACKAGE", package)
    monkeypatch.setenv(kernel_cache.CACHE_VARIABLE, str(tmp_path / "cache"))
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    return package


def test_an_edit_to_any_module_gives_a_new_cache_folder(sources: Path):
    before = kernel_cache.cache_directory()
    (sources / "models" / "kernels.py").write_text("y = 3\n")
    after = kernel_cache.cache_directory()
    assert after != before and after.parent == before.parent == kernel_cache.cache_root()
    (sources / "models" / "kernels.py").write_text("y = 2\n")
    assert kernel_cache.cache_directory() == before


def test_a_moved_module_gives_a_new_cache_folder(sources: Path):
    before = kernel_cache.cache_directory()
    (sources / "models" / "kernels.py").rename(sources / "models" / "other.py")
    assert kernel_cache.cache_directory() != before


def test_pruning_removes_only_the_other_sources_caches(sources: Path):
    current = kernel_cache.cache_directory()
    current.mkdir(parents=True)
    (current / "entry.nbi").write_text("kept")
    stale = [kernel_cache.cache_root() / name for name in ("0123456789abcdef", "fedcba9876543210")]
    for path in stale:
        path.mkdir()
        (path / "entry.nbi").write_text("old")
    assert sorted(kernel_cache.prune_stale_caches()) == sorted(stale)
    assert [path.name for path in kernel_cache.cache_root().iterdir()] == [current.name]
    assert (current / "entry.nbi").read_text() == "kept"


def test_a_numba_cache_dir_of_ones_own_is_used_as_it_is_and_never_pruned(
    sources: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    own = tmp_path / "own"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(own))
    assert kernel_cache.cache_directory() == own
    (kernel_cache.cache_root() / "0123456789abcdef").mkdir(parents=True)
    assert kernel_cache.prune_stale_caches() == []


def test_this_process_caches_in_the_folder_of_its_own_sources():
    """The package's import set numba's cache folder (numba read it when it was imported)."""
    import numba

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
