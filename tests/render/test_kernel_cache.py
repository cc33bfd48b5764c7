"""The kernel cache guard: a kernel cached before a helper file changed must not be reused."""

from __future__ import annotations

import os

from volvis.render.kernel_cache import drop_stale_kernel_caches


def _touch(path, mtime):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("x")
    os.utime(path, (mtime, mtime))


def test_caches_older_than_an_edited_helper_are_dropped(tmp_path):
    _touch(tmp_path / "kernels" / "composite.py", 1000)
    _touch(tmp_path / "kernels" / "__pycache__" / "composite.march-10.py311.nbi", 2000)
    _touch(tmp_path / "kernels" / "__pycache__" / "composite.march-10.py311.1.nbc", 2000)
    assert drop_stale_kernel_caches(tmp_path) == 0  # the cache is newer than every source

    _touch(tmp_path / "sampling.py", 3000)  # a helper the kernel inlines is edited
    assert drop_stale_kernel_caches(tmp_path) == 2
    assert not list(tmp_path.rglob("*.nb[ic]"))
