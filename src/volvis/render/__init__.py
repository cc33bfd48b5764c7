"""The renderer: ``render(volume, settings) -> RenderResult``, pure but for a derived-data cache."""

from volvis.render import kernel_cache

kernel_cache.install()

from volvis.render.budget import FrameBudget, render_progressive  # noqa: E402
from volvis.render.engine import (  # noqa: E402
    FrameTooCostly,
    RenderCancelled,
    RenderResult,
    kernel_ready,
    render,
)
from volvis.render.registry import MODES  # noqa: E402

__all__ = [
    "MODES",
    "FrameBudget",
    "FrameTooCostly",
    "RenderCancelled",
    "RenderResult",
    "kernel_ready",
    "render",
    "render_progressive",
]
