"""One registry maps every render mode to its kernel and the builder of the kernel's parameters."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from volvis.model.settings import RenderMode, RenderSettings
from volvis.model.volume import Volume
from volvis.render import arguments
from volvis.render.kernels.composite import composite_kernel
from volvis.render.kernels.isosurface import isosurface_kernel
from volvis.render.kernels.projection import maximum_kernel, mean_kernel, minimum_kernel
from volvis.render.kernels.slicer import slice_kernel


@dataclass(frozen=True)
class KernelEntry:
    """A mode's parallel kernel, the function building its parameter tuple and, for techniques
    that start each ray at the first block it must sample (``ray_starts``), the function giving
    that block map (0 = must sample; blocks of ``2**arguments.START_SHIFT`` cells)."""

    kernel: Callable[..., None]
    arguments: Callable[[Volume, RenderSettings], tuple]
    start_blocks: Callable[[Volume, RenderSettings], np.ndarray] | None = None


KERNELS: dict[RenderMode, KernelEntry] = {
    RenderMode.SLICER: KernelEntry(slice_kernel, arguments.slice_arguments),
    RenderMode.MIP: KernelEntry(maximum_kernel, arguments.maximum_arguments),
    RenderMode.MINIP: KernelEntry(minimum_kernel, arguments.minimum_arguments),
    RenderMode.AVERAGE: KernelEntry(mean_kernel, arguments.mean_arguments),
    RenderMode.COMPOSITE: KernelEntry(
        composite_kernel, arguments.composite_arguments, arguments.composite_start_blocks
    ),
    RenderMode.TF2D: KernelEntry(
        composite_kernel, arguments.tf2d_arguments, arguments.tf2d_start_blocks
    ),
    RenderMode.ISOSURFACE: KernelEntry(
        isosurface_kernel, arguments.isosurface_arguments, arguments.isosurface_start_blocks
    ),
}
