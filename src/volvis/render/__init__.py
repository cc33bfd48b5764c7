"""The renderer: ``render(volume, settings) -> RenderResult``, pure but for a derived-data cache."""

from volvis.render.engine import RenderCancelled, RenderResult, render
from volvis.render.registry import KERNELS

__all__ = ["KERNELS", "RenderCancelled", "RenderResult", "render"]
