"""Pointer interaction without a toolkit: the trackball and the standard views."""

from volvis.interaction.trackball import (
    DragMode,
    Trackball,
    Viewport,
    orbit,
    panned,
    reset,
    sphere_point,
    world_per_pixel,
    zoomed,
)
from volvis.interaction.views import STANDARD_VIEWS, standard_view

__all__ = [
    "STANDARD_VIEWS",
    "DragMode",
    "Trackball",
    "Viewport",
    "orbit",
    "panned",
    "reset",
    "sphere_point",
    "standard_view",
    "world_per_pixel",
    "zoomed",
]
