"""Numba's on-disk cache of this package's kernels, keyed on a hash of the kernels' sources.

Numba keys a cached function on its own source file's time stamp only, but every kernel here
inlines helpers from other files of the package (``sampling.py``, ``kernels/common.py``,
``kernels/cast.py``): after one of those is edited, a kernel loaded from the cache would run
the old code. So the kernels of ``volvis.render`` are cached in a folder of their own per
SHA-256 of the kernel sources (``<base>/<hash>/``): every module of the package that defines a
compiled function and every package module those import, transitively (:func:`kernel_sources`).
A cached kernel is fresh exactly when its folder's sources are the ones running, and editing a
module no kernel reads (the engine's Python side, a probe) compiles nothing. The build stamp of a
scene uses :func:`source_hash` of every file instead. Nothing is deleted on import: two
processes of two versions use two folders. ``<base>`` is ``$NUMBA_CACHE_DIR/volvis`` when
Numba's own cache folder is set, else ``$XDG_CACHE_HOME/volvis/kernels`` (``~/.cache/...``).
:func:`prune_other_versions` (run by ``volvis warmup``) removes the other versions' folders.
"""

from __future__ import annotations

import ast
import contextlib
import functools
import hashlib
import os
import re
import shutil
from collections.abc import Iterable
from pathlib import Path

from numba.core import caching, config

_PACKAGE = Path(__file__).resolve().parent


def _digest(package: Path, paths: Iterable[Path]) -> str:
    """SHA-256 (hex, first 16 digits) of the names (relative to ``package``) and contents of
    ``paths``."""
    digest = hashlib.sha256()
    for path in sorted(paths):
        digest.update(path.relative_to(package).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


@functools.cache
def source_hash(package: Path = _PACKAGE) -> str:
    """Digest of every ``.py`` file under ``package`` (the build stamp)."""
    return _digest(package, package.rglob("*.py"))


def _imported_modules(tree: ast.Module) -> set[str]:
    """Dotted names of the modules ``tree`` imports (absolute imports only)."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def _compiles(tree: ast.Module) -> bool:
    """Whether ``tree`` defines a function with a ``numba.…`` decorator."""
    return any(
        isinstance(node, ast.FunctionDef)
        and any("numba" in ast.unparse(decorator) for decorator in node.decorator_list)
        for node in ast.walk(tree)
    )


def kernel_sources(package: Path = _PACKAGE, name: str = "volvis.render") -> set[Path]:
    """The ``.py`` files under ``package`` (importable as ``name``) that define compiled
    functions, and the files of ``package`` they import, transitively."""
    files = {
        ".".join((name, *path.relative_to(package).with_suffix("").parts)): path
        for path in package.rglob("*.py")
    }
    trees = {module: ast.parse(path.read_bytes()) for module, path in files.items()}
    imports = {module: _imported_modules(tree) for module, tree in trees.items()}
    pending = [module for module, tree in trees.items() if _compiles(tree)]
    found: set[str] = set()
    while pending:
        module = pending.pop()
        if module not in found:
            found.add(module)
            pending.extend(n for n in imports[module] if n in files)
    return {files[module] for module in found}


@functools.cache
def kernel_hash(package: Path = _PACKAGE, name: str = "volvis.render") -> str:
    """Digest of :func:`kernel_sources` (the kernel cache's key).

    Finding the kernel sources parses every module (about 0.3 s), so the answer is remembered
    in ``<base>/kernel-hash.txt`` beside the digest of every source it was found from, and
    found afresh when any of them changed.
    """
    key = f"{name} {package} {_digest(package, package.rglob('*.py'))}"
    memo = cache_base() / "kernel-hash.txt"
    with contextlib.suppress(OSError, UnicodeDecodeError):
        remembered, _, value = memo.read_text(encoding="utf-8").partition("\n")
        if remembered == key and re.fullmatch("[0-9a-f]{16}", value):
            return value
    value = _digest(package, kernel_sources(package, name))
    with contextlib.suppress(OSError):  # a read-only cache folder: found again next time
        memo.parent.mkdir(parents=True, exist_ok=True)
        partial = memo.with_name(f".{memo.name}.{os.getpid()}")
        partial.write_text(f"{key}\n{value}", encoding="utf-8")
        os.replace(partial, memo)
    return value


def cache_base() -> Path:
    """The folder holding one cache folder per source version."""
    if config.CACHE_DIR:
        return Path(config.CACHE_DIR) / "volvis"
    home = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(home) / "volvis" / "kernels"


def cache_folder() -> Path:
    """The cache folder of the running kernel sources."""
    return cache_base() / kernel_hash()


class _SourceHashLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """Numba cache locator for functions defined in this package: the cache folder of the
    kernel sources' hash, and that hash as every function's source stamp."""

    def __init__(self, py_func, py_file):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        subpath = Path(py_file).resolve().relative_to(_PACKAGE).parent
        self._cache_path = str(cache_folder() / subpath)

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return kernel_hash()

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
    """Remove the cache folders of other kernel versions; returns how many were removed."""
    base = cache_base()
    if not base.is_dir():
        return 0
    removed = 0
    for folder in base.iterdir():
        if folder.is_dir() and folder.name != kernel_hash():
            shutil.rmtree(folder, ignore_errors=True)
            removed += 1
    return removed
