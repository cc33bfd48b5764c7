"""Compile every kernel ahead of time, so the first real frame does not wait for Numba.

A cold Numba compile takes several seconds per technique and voxel type; the results are cached
on disk (next to the package's sources), so doing it once at install time makes the desktop
app's first frames and the first command-line renders immediate.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from volvis.model.settings import ImageSettings, RenderMode, RenderSettings
from volvis.model.shading import Shading
from volvis.model.volume import Volume
from volvis.render.engine import render
from volvis.render.kernel_cache import prune_other_versions
from volvis.render.registry import MODES

#: The voxel types of the scans volvis meets most (CT/MRI: 8-bit, 16-bit signed and unsigned,
#: float data); other types compile on first use.
COMMON_DTYPES = ("uint8", "int16", "uint16", "float32")


def _tiny_volume(dtype: str) -> Volume:
    """An 8³ volume with a bright core, so every technique takes samples."""
    z, y, x = np.mgrid[:8, :8, :8]
    core = ((x - 3.5) ** 2 + (y - 3.5) ** 2 + (z - 3.5) ** 2 < 6).astype(np.float64)
    return Volume((core * 100 + x).astype(dtype), name=f"warm-up {dtype}")


def warm_up(
    dtypes: tuple[str, ...] = COMMON_DTYPES, progress: Callable[[float], None] | None = None
) -> int:
    """Remove other source versions' cached kernels, then render a tiny volume of each dtype in
    every mode and convert it to 8 bits; returns the number of renders. ``progress`` gets the
    fraction done after each."""
    prune_other_versions()
    modes = list(MODES)
    total = len(dtypes) * len(modes)
    for index, (dtype, mode) in enumerate((d, m) for d in dtypes for m in modes):
        volume = _tiny_volume(dtype)
        settings = RenderSettings.for_volume(
            volume,
            mode=RenderMode(mode),
            image=ImageSettings(width=8, height=8),
            shading=Shading(enabled=True),
        )
        render(volume, settings).rgba8()  # the 8-bit conversion is compiled too
        if progress is not None:
            progress((index + 1) / total)
    return total
