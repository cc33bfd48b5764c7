"""Memory free for new arrays now: what a reader or a volume builder may allocate at most.

The one place the platform is asked, below every layer that allocates volumes.
"""

from __future__ import annotations

import os

#: Fraction of the available memory left to the rest of the program when an array is allocated.
MEMORY_HEADROOM = 0.2
#: ... and at least this much.
MEMORY_HEADROOM_MIN_BYTES = 256 * 2**20


def physical_memory_bytes() -> int | None:
    """Installed physical memory, or None where the platform does not tell."""
    try:
        pages = os.sysconf("SC_PHYS_PAGES")
        page_bytes = os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None
    if pages <= 0 or page_bytes <= 0:
        return None
    return int(pages) * int(page_bytes)


def available_memory_bytes() -> int | None:
    """Memory available for new allocations now (Linux ``MemAvailable``), else physical memory."""
    try:
        with open("/proc/meminfo", "rb") as stream:
            for line in stream:
                if line.startswith(b"MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return physical_memory_bytes()


def usable_memory_bytes() -> int | None:
    """What one array may take: the available memory less :data:`MEMORY_HEADROOM` of it (and
    at least :data:`MEMORY_HEADROOM_MIN_BYTES`), for the rest of the program and the frames."""
    available = available_memory_bytes()
    if available is None:
        return None
    return max(0, available - max(int(available * MEMORY_HEADROOM), MEMORY_HEADROOM_MIN_BYTES))
