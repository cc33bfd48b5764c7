"""Pointer interaction without a toolkit: the trackball, the standard views, movie paths."""

from volvis.interaction.camera_paths import (
    AXES,
    camera_tour,
    distinct_cameras,
    interpolate_camera,
    turntable,
)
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
    "AXES",
    "STANDARD_VIEWS",
    "DragMode",
    "Trackball",
    "Viewport",
    "camera_tour",
    "distinct_cameras",
    "interpolate_camera",
    "orbit",
    "panned",
    "reset",
    "sphere_point",
    "standard_view",
    "turntable",
    "world_per_pixel",
    "zoomed",
]
