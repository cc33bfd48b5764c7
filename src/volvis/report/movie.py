"""Movies: render a camera path frame by frame and write it as an MP4 (H.264) or animated GIF.

``volvis animate`` and the app's File ▸ Export movie both write through :func:`write_movie`.
The renderer, imageio and Pillow are imported inside it, so ``volvis --help`` starts at once.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence

import numpy as np

from volvis.io.scenes import atomic_output
from volvis.model import RenderSettings, Volume

#: The movie formats by file name suffix.
MOVIE_FORMATS: dict[str, str] = {".mp4": "MP4 video (H.264)", ".gif": "Animated GIF"}


def _even(frame: np.ndarray) -> np.ndarray:
    """Pad a frame by repeating its last row / column so both sides are even (H.264 needs it)."""
    height, width = frame.shape[:2]
    return np.pad(frame, ((0, height % 2), (0, width % 2), (0, 0)), mode="edge")


def write_movie(
    path: str | os.PathLike[str],
    volume: Volume,
    frames: Sequence[RenderSettings],
    fps: int,
    *,
    progress: Callable[[float], None] | None = None,
    cancel: Callable[[], bool] | None = None,
) -> None:
    """Render each of ``frames`` and write them to ``path`` (``.mp4`` or ``.gif``) atomically.

    ``progress`` receives the fraction of the movie rendered; ``cancel`` is polled between bands
    of rows. When it returns True, or anything else interrupts the movie (Ctrl+C), no file is
    left behind and :class:`~volvis.render.RenderCancelled` (or the interruption) propagates.
    """
    import imageio.v2 as imageio_v2
    import imageio.v3 as imageio_v3

    from volvis.render import RenderCancelled, render

    report = progress if progress is not None else (lambda _fraction: None)
    gif = os.fspath(path).lower().endswith(".gif")
    with atomic_output(path) as temp:
        if gif:
            writer = imageio_v3.imopen(temp, "w", plugin="pillow", extension=".gif")
        else:
            writer = imageio_v2.get_writer(
                temp, format="FFMPEG", fps=fps, codec="libx264", quality=8, macro_block_size=1
            )
        try:
            for index, settings in enumerate(frames):
                rgb = render(
                    volume,
                    settings,
                    progress=lambda fraction, i=index: report((i + fraction) / len(frames)),
                    cancel=cancel,
                ).rgba8()[..., :3]
                if gif:
                    writer.write(rgb, duration=1000.0 / fps, loop=0)
                else:
                    writer.append_data(_even(rgb))
        finally:
            writer.close()
        if cancel is not None and cancel():
            raise RenderCancelled("the movie was cancelled")
