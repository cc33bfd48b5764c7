"""Keeps Numba's on-disk kernel cache honest for this package.

Numba keys a cached kernel on its own source file only, but every kernel here inlines helpers
from other files of the package (``sampling.py``, ``kernels/common.py``, ``kernels/cast.py``).
After one of those is edited, a kernel loaded from the cache would silently run the old code.
So before the kernels are imported, cache files older than the newest source of the package
are removed and the kernels compile afresh.
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def drop_stale_kernel_caches(package: Path = _PACKAGE) -> int:
    """Delete the Numba cache files (``*.nbi``, ``*.nbc``) under ``package`` that are older than
    its newest ``.py`` file; returns how many were removed (0 when the cache is current)."""
    newest_source = max(path.stat().st_mtime for path in package.rglob("*.py"))
    removed = 0
    for pattern in ("*.nbi", "*.nbc"):
        for cache_file in package.rglob(pattern):
            try:
                if cache_file.stat().st_mtime < newest_source:
                    cache_file.unlink()
                    removed += 1
            except OSError:
                continue  # another process removed it, or the folder is read-only
    return removed
