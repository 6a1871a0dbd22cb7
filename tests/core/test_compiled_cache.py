"""The compiled kernels' on-disk cache: one folder per state of the sources, stale ones pruned."""

from __future__ import annotations

from pathlib import Path

import pytest

from adaptive_force_control import compiled


@pytest.fixture
def sources(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A stand-in package of two modules, the cache root in tmp_path, no numba cache dir given."""
    package = tmp_path / "package"
    (package / "models").mkdir(parents=True)
    (package / "compiled.py").write_text("x = 1\n")
    (package / "models" / "kernels.py").write_text("y = 2\n")
    monkeypatch.setattr(compiled, "PACKAGE", package)
    monkeypatch.setenv(compiled.CACHE_VARIABLE, str(tmp_path / "cache"))
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    return package


def test_an_edit_to_any_module_gives_a_new_cache_folder(sources: Path):
    before = compiled.cache_directory()
    (sources / "models" / "kernels.py").write_text("y = 3\n")
    after = compiled.cache_directory()
    assert after != before and after.parent == before.parent == compiled.cache_root()
    (sources / "models" / "kernels.py").write_text("y = 2\n")
    assert compiled.cache_directory() == before


def test_a_moved_module_gives_a_new_cache_folder(sources: Path):
    before = compiled.cache_directory()
    (sources / "models" / "kernels.py").rename(sources / "models" / "other.py")
    assert compiled.cache_directory() != before


def test_pruning_removes_only_the_other_sources_caches(sources: Path):
    current = compiled.cache_directory()
    current.mkdir(parents=True)
    (current / "entry.nbi").write_text("kept")
    stale = [compiled.cache_root() / name for name in ("0123456789abcdef", "fedcba9876543210")]
    for path in stale:
        path.mkdir()
        (path / "entry.nbi").write_text("old")
    assert sorted(compiled.prune_stale_caches()) == sorted(stale)
    assert [path.name for path in compiled.cache_root().iterdir()] == [current.name]
    assert (current / "entry.nbi").read_text() == "kept"


def test_a_numba_cache_dir_of_ones_own_is_used_as_it_is_and_never_pruned(
    sources: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
):
    own = tmp_path / "own"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(own))
    assert compiled.cache_directory() == own
    (compiled.cache_root() / "0123456789abcdef").mkdir(parents=True)
    assert compiled.prune_stale_caches() == []


def test_this_process_caches_in_the_folder_of_its_own_sources():
    """The package's import set numba's cache folder (numba read it when it was imported)."""
    import numba

    assert Path(numba.config.CACHE_DIR) == compiled.cache_directory()
