"""The kernel cache: one folder per version of the package's sources, nothing deleted on import."""

from __future__ import annotations

from pathlib import Path

import numba
import pytest

from volvis.render import kernel_cache


@pytest.fixture
def private_cache(monkeypatch, tmp_path):
    """The remembered kernel hash of these test packages goes to a folder of the test's."""
    monkeypatch.setattr(numba.core.config, "CACHE_DIR", str(tmp_path / "numba-cache"))


def _package(tmp_path):
    """A package with a kernel, a helper it inlines, a module that imports the kernel, and one
    that nothing compiled reads."""
    tmp_path.mkdir(exist_ok=True)
    (tmp_path / "kernels").mkdir()
    (tmp_path / "kernels" / "march.py").write_text(
        "import numba\nfrom pkg.sampling import helper\n@numba.njit\ndef march():\n    pass\n"
    )
    (tmp_path / "sampling.py").write_text("helper = 1\n")
    (tmp_path / "engine.py").write_text("from pkg.kernels.march import march\n")
    (tmp_path / "probe.py").write_text("import numpy\n")
    return tmp_path


def _hashes(package):
    return (
        kernel_cache.source_hash.__wrapped__(package),
        kernel_cache.kernel_hash.__wrapped__(package, "pkg"),
    )


def test_the_kernel_sources_are_the_compiled_modules_and_what_they_import(tmp_path):
    package = _package(tmp_path)
    found = kernel_cache.kernel_sources(package, "pkg")
    assert found == {package / "kernels" / "march.py", package / "sampling.py"}


@pytest.mark.usefixtures("private_cache")
def test_the_kernel_hash_follows_the_kernel_sources_by_content(tmp_path):
    package = _package(tmp_path)
    source_before, kernel_before = _hashes(package)
    (package / "sampling.py").write_text("helper = 2\n")  # a helper the kernels inline
    assert kernel_cache.kernel_hash.__wrapped__(package, "pkg") != kernel_before
    (package / "sampling.py").write_text("helper = 1\n")
    assert _hashes(package) == (source_before, kernel_before)  # content, not time


@pytest.mark.usefixtures("private_cache")
def test_editing_a_module_no_kernel_reads_keeps_the_kernel_cache(tmp_path):
    package = _package(tmp_path)
    source_before, kernel_before = _hashes(package)
    (package / "probe.py").write_text("import numpy\nnumber = 2\n")
    (package / "engine.py").write_text("from pkg.kernels.march import march\nnumber = 2\n")
    source_after, kernel_after = _hashes(package)
    assert kernel_after == kernel_before
    assert source_after != source_before  # the build stamp still tells the versions apart


@pytest.mark.usefixtures("private_cache")
def test_the_kernel_hash_is_remembered_until_a_source_changes(tmp_path, monkeypatch):
    package = _package(tmp_path / "pkg")
    first = kernel_cache.kernel_hash.__wrapped__(package, "pkg")
    assert (kernel_cache.cache_base() / "kernel-hash.txt").is_file()
    found = []
    sources = kernel_cache.kernel_sources
    monkeypatch.setattr(
        kernel_cache, "kernel_sources", lambda *args: found.append(args) or sources(*args)
    )
    assert kernel_cache.kernel_hash.__wrapped__(package, "pkg") == first and not found
    (package / "sampling.py").write_text("helper = 2\n")
    assert kernel_cache.kernel_hash.__wrapped__(package, "pkg") != first and found


def test_numba_cache_dir_is_honoured(monkeypatch, tmp_path):
    monkeypatch.setattr(numba.core.config, "CACHE_DIR", str(tmp_path))
    assert kernel_cache.cache_folder() == tmp_path / "volvis" / kernel_cache.kernel_hash()


def test_without_numba_cache_dir_the_user_cache_is_used(monkeypatch, tmp_path):
    monkeypatch.setattr(numba.core.config, "CACHE_DIR", "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert kernel_cache.cache_base() == tmp_path / "volvis" / "kernels"


def test_kernels_are_cached_in_the_folder_of_the_running_sources(engine):
    from volvis.render.kernels.composite import composite_kernel

    locator = composite_kernel._cache._impl.locator
    folder = Path(locator.get_cache_path())
    assert folder.is_relative_to(kernel_cache.cache_folder())
    assert locator.get_source_stamp() == kernel_cache.kernel_hash()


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
    current = tmp_path / kernel_cache.kernel_hash()
    (current / "kernels").mkdir(parents=True)
    for index in range(others):
        (tmp_path / f"old{index}" / "kernels").mkdir(parents=True)
    assert kernel_cache.prune_other_versions() == others
    assert [path.name for path in tmp_path.iterdir()] == [current.name]
