"""Render settings: everything an image depends on besides the volume (docs/rendering.md)."""

from __future__ import annotations

import math
from enum import StrEnum
from typing import TYPE_CHECKING, Annotated

from pydantic import Field, model_validator

from volvis.model.base import Colour, Frozen
from volvis.model.camera import Camera
from volvis.model.shading import Shading
from volvis.model.transfer import TransferFunction1D, TransferFunction2D, TriangleWidget

if TYPE_CHECKING:
    from volvis.model.volume import Volume

#: Largest image side, pixels.
MAX_IMAGE_PX = 16384
#: Smallest sampling step, voxels: finer steps cost more than they show (the renderer also
#: refuses frames of absurd total cost, ``volvis.render.bands.MAX_FRAME_SAMPLES``).
MIN_STEP_VOXELS = 1.0 / 64.0
#: Largest sampling step, voxels.
MAX_STEP_VOXELS = 64.0


#: A voxel index along one axis (fractional where a box edge falls between voxel centres).
NonNegativeIndex = Annotated[float, Field(ge=0.0)]


class FrameTooCostly(ValueError):
    """Settings whose frame the renderer estimates at more samples than it casts in one frame
    (``volvis.render.bands.MAX_FRAME_SAMPLES``); the message names the settings to change."""


class ClusterError(RuntimeError):
    """A frame could not be cast on a Dask cluster (``volvis.render.distributed``): the
    scheduler did not answer, it has no workers, or they failed the frame; the message says
    which."""


class RenderMode(StrEnum):
    """The ray-casting techniques."""

    SLICER = "slicer"
    """One view-aligned plane through the centre, grey by value (or through the 1-D TF)."""
    MIP = "mip"
    """Maximum intensity along each ray."""
    MINIP = "minip"
    """Minimum intensity along each ray (inside the volume)."""
    AVERAGE = "average"
    """Mean value along each ray: an X-ray-like projection."""
    COMPOSITE = "composite"
    """Front-to-back compositing through the 1-D transfer function."""
    TF2D = "tf2d"
    """Compositing through Levoy's gradient-based 2-D transfer function (triangle widgets)."""
    ISOSURFACE = "isosurface"
    """First crossing of an iso value along the ray, refined and shaded in one colour."""


class ImageSettings(Frozen):
    """The picture: size in pixels and the colour behind the volume."""

    width: Annotated[int, Field(ge=1, le=MAX_IMAGE_PX)] = 512
    height: Annotated[int, Field(ge=1, le=MAX_IMAGE_PX)] = 512
    background: Colour = (0.0, 0.0, 0.0)


class Sampling(Frozen):
    """How densely rays are sampled and when they stop."""

    step_voxels: Annotated[float, Field(ge=MIN_STEP_VOXELS, le=MAX_STEP_VOXELS)] = Field(
        default=1.0,
        description="distance between samples, in units of the smallest voxel spacing "
        f"({MIN_STEP_VOXELS} to {MAX_STEP_VOXELS:g})",
    )
    early_termination: Annotated[float, Field(gt=0.0, le=1.0)] = Field(
        default=0.99, description="stop a ray once its opacity reaches this (1.0 disables)"
    )
    interactive_factor: Annotated[int, Field(ge=1, le=16)] = Field(
        default=3, description="k: while interacting, every k-th pixel fills its k×k block"
    )
    jitter: bool = Field(
        default=False,
        description="start each ray a fixed pseudo-random fraction of a step later (a hash of "
        "its pixel): wood-grain rings at coarse steps become fine noise",
    )
    pre_integrated: bool = Field(
        default=False,
        description="compositing through the 1-D TF classifies each segment between two "
        "samples, not each sample (pre-integration, Engel et al. 2001): coarse steps keep thin "
        "features of the transfer function",
    )


class GreyWindow(Frozen):
    """Value window that maps to black..white in the slicer, MIP, MinIP and average modes.

    ``None`` bounds follow the volume: low = min(0, volume min) and high = volume max, which is
    the specification's ``grey = value / max`` for data that starts at 0.
    """

    low: float | None = None
    high: float | None = None

    @model_validator(mode="after")
    def _ordered(self) -> GreyWindow:
        if self.low is None or self.high is None:
            return self
        if not self.low < self.high:
            raise ValueError(f"window low ({self.low}) must be below high ({self.high})")
        if not _usable_width(self.low, self.high):
            raise ValueError(
                f"window high - low ({self.high} - {self.low}) must be finite and at least "
                "1e-308 (values are scaled by its reciprocal)"
            )
        return self

    def resolve(self, value_range: tuple[float, float]) -> tuple[float, float]:
        """The (low, high) window for a volume with this value range (high > low)."""
        low = min(0.0, value_range[0]) if self.low is None else self.low
        high = value_range[1] if self.high is None else self.high
        if not _usable_width(low, high):
            high = low + 1.0 if _usable_width(low, low + 1.0) else low + abs(low)
        return (low, high)


def _usable_width(low: float, high: float) -> bool:
    """Whether ``high - low`` is positive and it and its reciprocal are finite (the kernels
    scale values by it)."""
    width = high - low
    return width > 0.0 and math.isfinite(width) and math.isfinite(1.0 / width)


class SlicerSettings(Frozen):
    """The slicer's plane and colouring."""

    offset: float = Field(
        default=0.0,
        description="plane offset from the centre along the view direction, world units",
    )
    use_tf: bool = Field(
        default=False, description="colour the slice through the 1-D transfer function"
    )


class IsoSurface(Frozen):
    """The iso value and colour of the isosurface mode."""

    value: float = 128.0
    color: Colour = (0.9, 0.85, 0.75)


#: A voxel index (x, y, z) of a crop box corner.
BoxCorner = tuple[NonNegativeIndex, NonNegativeIndex, NonNegativeIndex]
#: A crop box: its lower corner, then its upper corner (voxel indices, both included).
CropBox = tuple[BoxCorner, BoxCorner]


#: Most clipping planes the settings hold.
MAX_CLIP_PLANES = 6


class ClipPlane(Frozen):
    """A plane through the volume: what lies on the side its normal points away from is kept
    (``normal_xyz · (x − point_xyz) ≤ 0``)."""

    point_xyz: tuple[float, float, float] = Field(
        description="a point of the plane, physical coordinates (index × spacing + origin)"
    )
    normal_xyz: tuple[float, float, float] = Field(
        description="the plane's normal in physical coordinates (any non-zero length); the "
        "half it points away from is kept"
    )

    @model_validator(mode="after")
    def _normal_has_a_direction(self) -> ClipPlane:
        length = math.hypot(*self.normal_xyz)
        if not (math.isfinite(length) and length > 1e-12):
            raise ValueError(f"normal_xyz {self.normal_xyz} has no direction")
        return self


class FrontHalf(Frozen):
    """How the half of the volume in front of a cutting plane (the side its normal points to)
    is drawn; the half behind it is drawn with the settings' own technique and transfer
    functions."""

    mode: RenderMode | None = Field(
        default=None, description="technique of the front half; null: the front half is hidden"
    )
    tf1d: TransferFunction1D | None = Field(
        default=None, description="1-D transfer function of the front half; null: the settings'"
    )
    tf2d: TransferFunction2D | None = Field(
        default=None, description="2-D transfer function of the front half; null: the settings'"
    )
    isosurface: IsoSurface | None = Field(
        default=None, description="iso value and colour of the front half; null: the settings'"
    )
    opacity: Annotated[float, Field(ge=0.0, le=1.0)] = Field(
        default=1.0,
        description="the front half's picture is laid over the back half's with this opacity "
        "(0 to 1)",
    )


class CutPlane(ClipPlane):
    """A plane that cuts the volume in two: the half its normal points to (the front) is drawn
    as ``front`` says, the other half with the settings' technique, and along each ray the half
    it meets first is laid over the other."""

    front: FrontHalf = FrontHalf()


class CapStyle(StrEnum):
    """What the faces where clipping planes cut the volume open show."""

    NONE = "none"
    """Nothing: the volume behind the cut shows as it is."""
    GREY = "grey"
    """The slice through the plane, grey through the value window (as the slicer draws it)."""
    TF = "tf"
    """The slice through the plane, coloured by the 1-D transfer function."""


class Clip(Frozen):
    """What is cut away: nothing is drawn outside ``box`` or on the far side of a plane (in
    every technique); ``cut`` optionally splits what is left into two halves drawn with
    different techniques."""

    box: CropBox | None = Field(
        default=None,
        description="crop box in voxel indices [[x0, y0, z0], [x1, y1, z1]], corners "
        "included; null: the whole volume (a box beyond the volume is cut to it)",
    )
    planes: tuple[ClipPlane, ...] = Field(
        default=(),
        max_length=MAX_CLIP_PLANES,
        description="clipping planes, combined with the box: only what every one keeps is drawn",
    )
    cut: CutPlane | None = Field(
        default=None,
        description="cutting plane with a front and a back technique (counts as one of the "
        f"{MAX_CLIP_PLANES} planes); null: none",
    )
    cap: CapStyle = Field(
        default=CapStyle.NONE,
        description="what each clipping plane's cut face shows (none, grey, tf): the slice "
        "through the plane where rays enter the volume through it, in every technique but the "
        "slicer",
    )

    @model_validator(mode="after")
    def _corners_in_order(self) -> Clip:
        if self.box is not None and not all(
            low < high for low, high in zip(*self.box, strict=True)
        ):
            raise ValueError(f"box {self.box}: each lower corner index must be below the upper")
        if len(self.planes) + (self.cut is not None) > MAX_CLIP_PLANES:
            raise ValueError(
                f"{len(self.planes)} clipping planes and a cutting plane: at most "
                f"{MAX_CLIP_PLANES} planes in all"
            )
        return self


class RenderSettings(Frozen):
    """All settings of one rendered image; frozen, validated, JSON round trip."""

    mode: RenderMode = RenderMode.COMPOSITE
    camera: Camera = Camera()
    image: ImageSettings = ImageSettings()
    sampling: Sampling = Sampling()
    window: GreyWindow = GreyWindow()
    tf1d: TransferFunction1D = TransferFunction1D()
    tf2d: TransferFunction2D = TransferFunction2D()
    shading: Shading = Shading()
    slicer: SlicerSettings = SlicerSettings()
    isosurface: IsoSurface = IsoSurface()
    clip: Clip = Clip()

    @classmethod
    def for_volume(cls, volume: Volume, **fields) -> RenderSettings:
        """Defaults that follow a volume: the VolVis ramp over its value range, the template widget.

        The template widget needs the volume's largest gradient magnitude: one pass over the
        voxels that stores nothing (the gradient volume is computed only by frames that read
        it).
        """
        low, high = volume.value_range
        defaults = {
            "tf1d": TransferFunction1D.ramp(low, high),
            "tf2d": TransferFunction2D(
                widgets=(TriangleWidget.template(high, volume.max_gradient),)
            ),
            "isosurface": IsoSurface(value=(low + high) / 2.0),
        }
        return cls(**(defaults | fields))
