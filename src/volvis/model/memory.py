"""Memory free for new arrays now, and the budget for volume data.

The one place the platform is asked, below every layer that allocates volumes. The usable memory
(:func:`usable_memory_bytes`) is what one array may take at most; the memory budget
(:func:`memory_budget_bytes`) is what volume data should take, a choice of the user's: it picks
the pyramid level a multiresolution reader opens. Sizes given as text (``"4GiB"``) are parsed
by :func:`parse_size` only.
"""

from __future__ import annotations

import math
import os
import re
from contextvars import ContextVar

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


def address_space_left_bytes() -> int | None:
    """What the process's address-space limit (``ulimit -v``, ``RLIMIT_AS``) leaves to map
    beyond what is mapped now (Linux); None where there is no limit or it cannot be told."""
    try:
        import resource

        soft, _hard = resource.getrlimit(resource.RLIMIT_AS)
        if soft == resource.RLIM_INFINITY:
            return None
        with open("/proc/self/status", "rb") as stream:
            for line in stream:
                if line.startswith(b"VmSize:"):
                    return max(0, soft - int(line.split()[1]) * 1024)
    except (ImportError, OSError, ValueError, IndexError):
        pass
    return None


def usable_memory_bytes() -> int | None:
    """What one array may take: the available memory (no more than the address-space limit
    leaves) less :data:`MEMORY_HEADROOM` of it (and at least :data:`MEMORY_HEADROOM_MIN_BYTES`),
    for the rest of the program and the frames."""
    available = available_memory_bytes()
    if available is None:
        return None
    left = address_space_left_bytes()
    if left is not None:
        available = min(available, left)
    return max(0, available - max(int(available * MEMORY_HEADROOM), MEMORY_HEADROOM_MIN_BYTES))


#: Share of the physical memory the volume data may take unless the user says otherwise.
MEMORY_BUDGET_FRACTION = 0.5
#: The environment variable that sets the memory budget, a size :func:`parse_size` reads.
MEMORY_BUDGET_ENV = "VOLVIS_MEMORY_BUDGET"
#: The budget in bytes for the reads of this context (the command line's ``--memory-budget``);
#: None: the environment variable, else the default share.
MEMORY_BUDGET_BYTES: ContextVar[int | None] = ContextVar("memory_budget_bytes", default=None)
#: The largest size :func:`parse_size` accepts (1 EiB).
MAX_SIZE_BYTES = 2**60

#: Bytes per unit of a size, by the unit's name in lower case ("" and "b": bytes).
_SIZE_UNITS = {
    "": 1,
    "b": 1,
    **{f"{prefix}b": 1000**power for power, prefix in enumerate("kmgtp", 1)},
    **{f"{prefix}ib": 1024**power for power, prefix in enumerate("kmgtp", 1)},
}
_SIZE = re.compile(r"\s*((?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([A-Za-z%]*)\s*")


class SizeError(ValueError):
    """A size given as text (an option, an environment variable) is not a size."""


def parse_size(text: str) -> int:
    """Bytes of a size such as ``"4GiB"``, ``"512MiB"``, ``"512MB"``, ``"2e9"`` or ``"25%"``.

    Units: B, kB/MB/GB/TB/PB (powers of 1000), KiB/MiB/GiB/TiB/PiB (powers of 1024), any case;
    a number alone counts bytes; a percentage is of the physical memory.

    Raises
    ------
    SizeError
        The text is not a positive size of at most :data:`MAX_SIZE_BYTES`, naming what is wrong.
    """
    text, shown = str(text), _shown(str(text))
    match = _SIZE.fullmatch(text)
    if match is None:
        raise SizeError(f"{shown} is not a size (e.g. 4GiB, 512MB, 2e9, 25%)")
    number = float(match[1])
    unit = match[2].lower()
    if unit == "%":
        physical = physical_memory_bytes()
        if physical is None:
            raise SizeError(f"{shown}: the physical memory of this machine is not known")
        scale = physical / 100
    elif unit in _SIZE_UNITS:
        scale = _SIZE_UNITS[unit]
    else:
        raise SizeError(
            f"{shown}: unknown unit {_shown(match[2])} (B, kB, MB, GB, KiB, MiB, GiB, …)"
        )
    size = number * scale
    if not math.isfinite(size) or size < 1 or size > MAX_SIZE_BYTES:
        raise SizeError(f"{shown} must be a size from 1 byte to 1 EiB")
    return int(size)


def _shown(text: str, limit: int = 40) -> str:
    """``text`` quoted for a message, cut to ``limit`` characters."""
    return repr(text if len(text) <= limit else text[: limit - 1] + "…")


def memory_budget_bytes() -> int | None:
    """The memory budget for volume data: :data:`MEMORY_BUDGET_BYTES` when set, else the
    :data:`MEMORY_BUDGET_ENV` environment variable, else :data:`MEMORY_BUDGET_FRACTION` of the
    physical memory (None where the platform does not tell it).

    Raises
    ------
    SizeError
        The environment variable does not hold a size (the message names it).
    """
    chosen = MEMORY_BUDGET_BYTES.get()
    if chosen is not None:
        return chosen
    text = os.environ.get(MEMORY_BUDGET_ENV, "").strip()
    if text:
        try:
            return parse_size(text)
        except SizeError as error:
            raise SizeError(f"{MEMORY_BUDGET_ENV}: {error}") from None
    physical = physical_memory_bytes()
    return None if physical is None else int(physical * MEMORY_BUDGET_FRACTION)
