"""What one array may take: the memory available now, within the address-space limit."""

from __future__ import annotations

from pathlib import Path

import pytest

from volvis.model import memory

resource = pytest.importorskip("resource")


def test_an_address_space_limit_bounds_what_an_array_may_take(monkeypatch):
    monkeypatch.setattr(memory, "available_memory_bytes", lambda: 64 * 2**30)
    mapped = memory.address_space_left_bytes()
    monkeypatch.setattr(resource, "getrlimit", lambda _which: (resource.RLIM_INFINITY,) * 2)
    unlimited = memory.usable_memory_bytes()
    assert memory.address_space_left_bytes() is None and unlimited > 32 * 2**30
    status = Path("/proc/self/status").read_text()
    size = int(next(line for line in status.splitlines() if line.startswith("VmSize:")).split()[1])
    limit = size * 1024 + 2 * 2**30  # 2 GiB beyond what is mapped
    monkeypatch.setattr(resource, "getrlimit", lambda _which: (limit, resource.RLIM_INFINITY))
    left = memory.address_space_left_bytes()
    assert 1.5 * 2**30 < left <= 2 * 2**30
    assert memory.usable_memory_bytes() < left
    assert mapped is None or mapped >= 0
