"""Facts about a volume, JSON-ready: what ``volvis info`` prints and the report's metadata table."""

from __future__ import annotations

import json
from typing import Any

from volvis.model import Volume

#: Metadata keys shown in their own line (the rest appear under "metadata").
_OWN_LINES = {"format"}


def volume_facts(volume: Volume, source: str) -> dict[str, Any]:
    """Format, dims (x, y, z), dtype, spacing, origin, value range, size and digest, JSON-ready.

    Parameters
    ----------
    volume
        The volume.
    source
        Where it came from, as the user gave it (a path, "the built-in demo volume", …).
    """
    low, high = volume.value_range
    metadata = {k: v for k, v in volume.metadata.items() if k not in _OWN_LINES}
    return {
        "source": source,
        "format": str(volume.metadata.get("format", "unknown")),
        "shape_xyz": list(volume.shape_xyz),
        "dtype": str(volume.data.dtype),
        "spacing_xyz": list(volume.spacing),
        "origin_xyz": list(volume.origin),
        "min": _number(low),
        "max": _number(high),
        "nbytes": volume.nbytes,
        "sha256": volume.sha256,
        "metadata": json.loads(json.dumps(metadata, default=str)),
    }


def _number(value: float) -> int | float:
    """An integral float as int (so uint8 data shows 0..255, not 0.0..255.0)."""
    return int(value) if float(value).is_integer() else float(value)
