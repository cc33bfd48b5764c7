"""Progress bars on a terminal, and the long steps that show one: the gradient, a frame.

The renderer (and its Numba kernels) is imported inside the functions that need it, so
``volvis --help`` and ``volvis scene`` start quickly.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

from volvis.model import RenderSettings, Volume

if TYPE_CHECKING:
    from volvis.render import RenderResult


@contextlib.contextmanager
def progress_bar(description: str) -> Iterator[Callable[[float], None]]:
    """A progress callback taking fractions 0..1: a tqdm bar on a terminal, silent otherwise."""
    from tqdm import tqdm

    stream = sys.stderr
    enabled = hasattr(stream, "isatty") and stream.isatty()
    with tqdm(
        total=100,
        desc=description,
        unit="%",
        leave=False,
        file=stream,
        disable=not enabled,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
    ) as bar:

        def update(fraction: float) -> None:
            bar.update(max(0.0, min(100.0, 100.0 * fraction)) - bar.n)

        yield update


def ensure_gradient(volume: Volume) -> None:
    """Compute the volume's gradient (cached on it) with a progress bar, unless frames work it
    out at each sample (``render.derived.live_gradients``)."""
    from volvis.render.derived import live_gradients

    if not volume.has_gradient and not live_gradients(volume):
        with progress_bar("gradient") as update:
            volume.gradient(update)


def ensure_gradient_for(volume: Volume, settings: RenderSettings) -> None:
    """Compute the volume's gradient (with a progress bar) if rendering ``settings`` reads it."""
    from volvis.render.registry import reads_gradient

    if reads_gradient(settings):
        ensure_gradient(volume)


def render_frame(volume: Volume, settings: RenderSettings, cluster: Any = None) -> RenderResult:
    """Render one full frame with progress bars for the gradient (when needed) and the rows
    (on the Dask cluster of the ``distributed.Client`` ``cluster``, if given)."""
    from volvis.render import render

    if cluster is not None:
        return render(volume, settings, cluster=cluster)
    ensure_gradient_for(volume, settings)
    with progress_bar("rendering") as update:
        return render(volume, settings, progress=update)
