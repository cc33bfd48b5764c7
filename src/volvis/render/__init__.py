"""The renderer: ``render(volume, settings) -> RenderResult``, pure but for a derived-data cache."""

from volvis.render.kernel_cache import drop_stale_kernel_caches

drop_stale_kernel_caches()

from volvis.render.engine import RenderCancelled, RenderResult, render  # noqa: E402
from volvis.render.registry import KERNELS  # noqa: E402

__all__ = ["KERNELS", "RenderCancelled", "RenderResult", "render"]
