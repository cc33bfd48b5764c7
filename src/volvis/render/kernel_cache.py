"""Numba's on-disk cache of this package's kernels, keyed on a hash of the package's sources.

Numba keys a cached function on its own source file's time stamp only, but every kernel here
inlines helpers from other files of the package (``sampling.py``, ``kernels/common.py``,
``kernels/cast.py``): after one of those is edited, a kernel loaded from the cache would run
the old code. So the kernels of ``volvis.render`` are cached in a folder of their own per
SHA-256 of every ``.py`` file of the package (``<base>/<hash>/``), and a cached kernel is fresh
exactly when its folder's sources are the ones running. Nothing is deleted on import: two
processes of two versions use two folders. ``<base>`` is ``$NUMBA_CACHE_DIR/volvis`` when
Numba's own cache folder is set, else ``$XDG_CACHE_HOME/volvis/kernels`` (``~/.cache/...``).
:func:`prune_other_versions` (run by ``volvis warmup``) removes the other versions' folders.
"""

from __future__ import annotations

import functools
import hashlib
import os
import shutil
from pathlib import Path

from numba.core import caching, config

_PACKAGE = Path(__file__).resolve().parent


@functools.cache
def source_hash(package: Path = _PACKAGE) -> str:
    """SHA-256 (hex, first 16 digits) of the names and contents of every ``.py`` file under
    ``package``."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def cache_base() -> Path:
    """The folder holding one cache folder per source version."""
    if config.CACHE_DIR:
        return Path(config.CACHE_DIR) / "volvis"
    home = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(home) / "volvis" / "kernels"


def cache_folder() -> Path:
    """The cache folder of the running sources."""
    return cache_base() / source_hash()


class _SourceHashLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """Numba cache locator for functions defined in this package: the cache folder of the
    package's source hash, and that hash as every function's source stamp."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        subpath = Path(py_file).resolve().relative_to(_PACKAGE).parent
        self._cache_path = str(cache_folder() / subpath)

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return source_hash()

    @classmethod
    def from_function(cls, py_func, py_file):
        """A locator for a function of this package (None for any other, which Numba's own
        locators then place)."""
        if not Path(py_file).resolve().is_relative_to(_PACKAGE):
            return None
        return super().from_function(py_func, py_file)


def install() -> None:
    """Place the package's kernels in the per-source-hash cache (call before any kernel module
    is imported: Numba picks a function's cache folder when it is decorated)."""
    locators = caching.CompileResultCacheImpl._locator_classes
    if _SourceHashLocator not in locators:
        locators.insert(0, _SourceHashLocator)


def prune_other_versions() -> int:
    """Remove the cache folders of other source versions; returns how many were removed."""
    base = cache_base()
    if not base.is_dir():
        return 0
    removed = 0
    for folder in base.iterdir():
        if folder.is_dir() and folder.name != source_hash():
            shutil.rmtree(folder, ignore_errors=True)
            removed += 1
    return removed
