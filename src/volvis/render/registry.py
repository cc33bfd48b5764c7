"""One registry maps every render mode to its kernel and the builder of the kernel's arguments."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from volvis.model.settings import RenderMode, RenderSettings
from volvis.model.volume import Volume
from volvis.render import arguments
from volvis.render.kernels.composite import composite_kernel
from volvis.render.kernels.isosurface import isosurface_kernel
from volvis.render.kernels.projection import projection_kernel
from volvis.render.kernels.slicer import slicer_kernel


@dataclass(frozen=True)
class KernelEntry:
    """A mode's kernel and the function building its mode-specific arguments."""

    kernel: Callable[..., None]
    arguments: Callable[[Volume, RenderSettings], tuple]


KERNELS: dict[RenderMode, KernelEntry] = {
    RenderMode.SLICER: KernelEntry(slicer_kernel, arguments.slicer_arguments),
    RenderMode.MIP: KernelEntry(projection_kernel, arguments.mip_arguments),
    RenderMode.MINIP: KernelEntry(projection_kernel, arguments.minip_arguments),
    RenderMode.AVERAGE: KernelEntry(projection_kernel, arguments.average_arguments),
    RenderMode.COMPOSITE: KernelEntry(composite_kernel, arguments.composite_arguments),
    RenderMode.TF2D: KernelEntry(composite_kernel, arguments.tf2d_arguments),
    RenderMode.ISOSURFACE: KernelEntry(isosurface_kernel, arguments.isosurface_arguments),
}
