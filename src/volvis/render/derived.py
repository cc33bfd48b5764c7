"""Cache of data derived from a volume (block ranges), kept as long as the volume lives."""

from __future__ import annotations

import threading
import weakref
from collections.abc import Callable
from typing import Any

from volvis.model.volume import Volume

_cache: weakref.WeakKeyDictionary[Volume, dict[str, Any]] = weakref.WeakKeyDictionary()
_lock = threading.Lock()


def derived(volume: Volume, key: str, compute: Callable[[], Any]) -> Any:
    """Return ``compute()`` for ``volume`` under ``key``, computing it once per volume."""
    with _lock:
        entries = _cache.setdefault(volume, {})
        if key not in entries:
            entries[key] = compute()
        return entries[key]
