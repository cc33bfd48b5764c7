"""The kernel cache: one folder per version of the package's sources, nothing deleted on import."""

from __future__ import annotations

from pathlib import Path

import numba
import pytest

from volvis.render import kernel_cache


def test_the_source_hash_follows_every_source_file(tmp_path):
    (tmp_path / "kernels").mkdir()
    (tmp_path / "kernels" / "composite.py").write_text("march = 1\n")
    (tmp_path / "sampling.py").write_text("helper = 1\n")
    before = kernel_cache.source_hash.__wrapped__(tmp_path)
    (tmp_path / "sampling.py").write_text("helper = 2\n")  # a helper the kernels inline
    assert kernel_cache.source_hash.__wrapped__(tmp_path) != before
    (tmp_path / "sampling.py").write_text("helper = 1\n")
    assert kernel_cache.source_hash.__wrapped__(tmp_path) == before  # content, not time


def test_numba_cache_dir_is_honoured(monkeypatch, tmp_path):
    monkeypatch.setattr(numba.core.config, "CACHE_DIR", str(tmp_path))
    assert kernel_cache.cache_folder() == tmp_path / "volvis" / kernel_cache.source_hash()


def test_without_numba_cache_dir_the_user_cache_is_used(monkeypatch, tmp_path):
    monkeypatch.setattr(numba.core.config, "CACHE_DIR", "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert kernel_cache.cache_base() == tmp_path / "volvis" / "kernels"


def test_kernels_are_cached_in_the_folder_of_the_running_sources(engine):
    from volvis.render.kernels.composite import composite_kernel

    locator = composite_kernel._cache._impl.locator
    folder = Path(locator.get_cache_path())
    assert folder.is_relative_to(kernel_cache.cache_folder())
    assert locator.get_source_stamp() == kernel_cache.source_hash()


def test_functions_outside_the_package_keep_numbas_own_cache_places():
    assert (
        kernel_cache._SourceHashLocator.from_function(
            test_functions_outside_the_package_keep_numbas_own_cache_places, __file__
        )
        is None
    )


@pytest.mark.parametrize("others", [0, 2])
def test_warmup_prunes_only_other_versions(monkeypatch, tmp_path, others):
    monkeypatch.setattr(kernel_cache, "cache_base", lambda: tmp_path)
    current = tmp_path / kernel_cache.source_hash()
    (current / "kernels").mkdir(parents=True)
    for index in range(others):
        (tmp_path / f"old{index}" / "kernels").mkdir(parents=True)
    assert kernel_cache.prune_other_versions() == others
    assert [path.name for path in tmp_path.iterdir()] == [current.name]
