"""The render modes' registry: every fact about a technique, on one entry per mode.

A new technique needs its kernel (``kernels/``), its parameter builder (``arguments.py``), an
entry here, its reference implementation (``tests/render/reference.py``) and its section in
``docs/rendering.md``; the GUI, the CLI and the engine read everything else from the entry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from volvis.analysis.downsample import Reduction
from volvis.model.settings import RenderMode, RenderSettings
from volvis.model.volume import Volume
from volvis.render import arguments
from volvis.render.cut import frame_parts
from volvis.render.derived import kernel_gradient, live_gradients
from volvis.render.kernels.composite import composite_kernel
from volvis.render.kernels.isosurface import isosurface_kernel
from volvis.render.kernels.projection import maximum_kernel, mean_kernel, minimum_kernel
from volvis.render.kernels.slicer import slice_kernel
from volvis.render.sampling import LIVE_GRADIENT


class Merge(StrEnum):
    """How the partial images of a frame's parts, cast over sub-volumes, make the frame
    (sort-last compositing, ``volvis.render.distributed``)."""

    OVER = "over"
    """Premultiplied colour and opacity, laid front to back (the over operator)."""
    MAX = "max"
    """The greatest grey level of the parts whose rays met their sub-volume."""
    MIN = "min"
    """The least grey level of the parts whose rays met their sub-volume."""
    MEAN = "mean"
    """The parts' windowed means weighted by their sample counts, then clipped to [0, 1]."""


class GradientUse(StrEnum):
    """When a technique reads the gradient volume (16 bytes a voxel, computed on first need)."""

    NEVER = "never"
    WHEN_SHADED = "when shaded"
    ALWAYS = "always"


#: Stand-in (flat) gradient for frames that do not read it; read-only like a volume's, so the
#: kernels' compiled type is the same either way. Kernels read gradients flat (C order).
NO_GRADIENT = np.zeros(2 * 2 * 2 * 4, dtype=np.float32)
NO_GRADIENT.flags.writeable = False


@dataclass(frozen=True)
class ModeEntry:
    """One technique: what it is called, what it reads, and how it is cast.

    Attributes
    ----------
    label
        What the GUI's mode box and status bar say.
    kernel
        The parallel kernel (see ``volvis.render.kernels``).
    arguments
        ``(volume, settings, gradient) -> params``: the kernel's parameter tuple; ``gradient``
        is the flat gradient volume when the frame reads it, else ``NO_GRADIENT``.
    sections
        The settings sections the technique reads besides camera and image (``"sampling"``,
        ``"window"``, ``"tf1d"``, ``"tf2d"``, ``"shading"``, ``"slicer"``, ``"isosurface"``):
        the GUI greys out the others' fields.
    gradient
        When frames read the gradient volume.
    start_blocks
        For techniques that start each ray at the first block it must sample (``ray_starts``):
        ``(volume, settings) -> map`` (0 = must sample; blocks of ``2**arguments.START_SHIFT``
        cells); None: rays start where they enter the volume.
    capped
        Whether the clipping planes' cut faces show their slice (``clip.cap``, ``caps.py``);
        not for the slicer, which shows one plane.
    detail
        How a coarser level of detail summarises a block of voxels for the technique's frames
        while the user drags (``levels.py``); None: always the full resolution (the slicer's
        one plane is cheap, and the 2-D TF classifies by the gradient per voxel, which a
        coarser level changes).
    pre_integrable
        Whether ``sampling.pre_integrated`` classifies its segments (compositing through the
        1-D TF; its arguments builder reads the setting).
    merge
        How the parts of a frame cast over sub-volumes combine (:class:`Merge`); None: the
        technique is cast whole, on the machine that holds the volume (the slicer's one sample a
        pixel).
    """

    label: str
    kernel: Callable[..., None]
    arguments: Callable[[Volume, RenderSettings, np.ndarray], tuple]
    sections: frozenset[str]
    gradient: GradientUse = GradientUse.NEVER
    start_blocks: Callable[[Volume, RenderSettings], np.ndarray] | None = None
    capped: bool = True
    detail: Reduction | None = None
    pre_integrable: bool = False
    merge: Merge | None = Merge.OVER

    @property
    def uses_grey_window(self) -> bool:
        """Whether the technique draws values grey through the value window."""
        return "window" in self.sections

    @property
    def can_be_shaded(self) -> bool:
        """Whether Phong's constants apply (``shading.enabled`` turns it on where optional)."""
        return "shading" in self.sections

    def reads_gradient(self, settings: RenderSettings) -> bool:
        """Whether a frame with ``settings`` reads the gradient volume."""
        return self.gradient is GradientUse.ALWAYS or (
            self.gradient is GradientUse.WHEN_SHADED and settings.shading.enabled
        )

    def gradient_of(self, volume: Volume, settings: RenderSettings) -> np.ndarray:
        """The flat gradient volume the kernel reads, ``LIVE_GRADIENT`` where the kernel works
        it out (``derived.live_gradients``), or ``NO_GRADIENT``."""
        if not self.reads_gradient(settings):
            return NO_GRADIENT
        if live_gradients(volume):
            return LIVE_GRADIENT
        return kernel_gradient(volume).reshape(-1)


_GREY = frozenset({"sampling", "window"})

MODES: dict[RenderMode, ModeEntry] = {
    RenderMode.SLICER: ModeEntry(
        "Slicer",
        slice_kernel,
        arguments.slice_arguments,
        frozenset({"window", "tf1d", "slicer"}),
        capped=False,
        merge=None,
    ),
    RenderMode.MIP: ModeEntry(
        "Maximum intensity projection (MIP)",
        maximum_kernel,
        arguments.maximum_arguments,
        _GREY,
        detail=Reduction.MAX,
        merge=Merge.MAX,
    ),
    RenderMode.MINIP: ModeEntry(
        "Minimum intensity projection",
        minimum_kernel,
        arguments.minimum_arguments,
        _GREY,
        detail=Reduction.MIN,
        merge=Merge.MIN,
    ),
    RenderMode.AVERAGE: ModeEntry(
        "Average (X-ray)",
        mean_kernel,
        arguments.mean_arguments,
        _GREY,
        detail=Reduction.MEAN,
        merge=Merge.MEAN,
    ),
    RenderMode.COMPOSITE: ModeEntry(
        "Compositing (1-D transfer function)",
        composite_kernel,
        arguments.composite_arguments,
        frozenset({"sampling", "tf1d", "shading"}),
        GradientUse.WHEN_SHADED,
        arguments.composite_start_blocks,
        detail=Reduction.MEAN,
        pre_integrable=True,
    ),
    RenderMode.TF2D: ModeEntry(
        "2-D transfer function (Levoy)",
        composite_kernel,
        arguments.tf2d_arguments,
        frozenset({"sampling", "tf2d", "shading"}),
        GradientUse.ALWAYS,
        arguments.tf2d_start_blocks,
    ),
    RenderMode.ISOSURFACE: ModeEntry(
        "Isosurface",
        isosurface_kernel,
        arguments.isosurface_arguments,
        frozenset({"sampling", "isosurface", "shading"}),
        GradientUse.ALWAYS,
        arguments.isosurface_start_blocks,
        detail=Reduction.MEAN,
    ),
}


def reads_gradient(settings: RenderSettings) -> bool:
    """Whether rendering ``settings`` reads the gradient volume, in either half of a cut (so
    front ends can compute it first, with progress)."""
    return any(MODES[part.mode].reads_gradient(part) for part in frame_parts(settings))
