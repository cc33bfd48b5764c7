"""Frozen, validated value objects: the volume and every setting an image depends on."""

from volvis.model.camera import Camera, Projection
from volvis.model.settings import (
    GreyWindow,
    ImageSettings,
    IsoSurface,
    RenderMode,
    RenderSettings,
    Sampling,
    SlicerSettings,
)
from volvis.model.shading import Shading
from volvis.model.transfer import (
    ControlPoint,
    TransferFunction1D,
    TransferFunction2D,
    TriangleWidget,
)
from volvis.model.volume import Volume

__all__ = [
    "Camera",
    "ControlPoint",
    "GreyWindow",
    "ImageSettings",
    "IsoSurface",
    "Projection",
    "RenderMode",
    "RenderSettings",
    "Sampling",
    "Shading",
    "SlicerSettings",
    "TransferFunction1D",
    "TransferFunction2D",
    "TriangleWidget",
    "Volume",
]
