"""Movies: render a camera path frame by frame and write it as an MP4 (H.264) or animated GIF.

``volvis animate`` and the app's File ▸ Export movie both write through :func:`write_movie`.
The renderer, imageio and Pillow are imported inside it, so ``volvis --help`` starts at once.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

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
    cluster: Any = None,
) -> None:
    """Render each of ``frames`` and write them to ``path`` (``.mp4`` or ``.gif``) atomically
    (on the Dask cluster of the ``distributed.Client`` ``cluster``, if given: frame-parallel
    where the volume fits a worker, else each frame sort-last, ``distributed.frames``).

    Each frame goes to the encoder as soon as it is rendered, so memory holds one frame, not
    the movie. ``progress`` receives the fraction of the movie rendered; ``cancel`` is polled
    between bands of rows. When it returns True, or anything else interrupts the movie (Ctrl+C),
    no file is left behind and :class:`~volvis.render.RenderCancelled` (or the interruption)
    propagates.
    """
    from volvis.render import RenderCancelled, render

    report = progress if progress is not None else (lambda _fraction: None)
    frame_writer = _gif_frames if os.fspath(path).lower().endswith(".gif") else _mp4_frames
    if cluster is None:
        results = (
            render(
                volume,
                settings,
                progress=lambda fraction, i=index: report((i + fraction) / len(frames)),
                cancel=cancel,
            )
            for index, settings in enumerate(frames)
        )
    else:
        from volvis.render import distributed

        results = distributed.frames(cluster, volume, frames, cancel=cancel)
    with atomic_output(path) as temp, frame_writer(temp, fps) as append:
        for index, result in enumerate(results):
            append(result.rgba8()[..., :3])
            report((index + 1) / len(frames))
        if cancel is not None and cancel():
            raise RenderCancelled("the movie was cancelled")


@contextlib.contextmanager
def _mp4_frames(path: Path, fps: int) -> Iterator[Callable[[np.ndarray], None]]:
    """Append ``(H, W, 3)`` frames to an H.264 MP4: imageio-ffmpeg pipes each to ffmpeg."""
    import imageio.v2 as imageio_v2

    with imageio_v2.get_writer(
        path, format="FFMPEG", fps=fps, codec="libx264", quality=8, macro_block_size=1
    ) as writer:
        yield lambda rgb: writer.append_data(_even(rgb))


@contextlib.contextmanager
def _gif_frames(path: Path, fps: int) -> Iterator[Callable[[np.ndarray], None]]:
    """Append ``(H, W, 3)`` frames to an animated GIF, each written as it comes with Pillow's
    GIF blocks (``getheader`` / ``getdata``): each frame gets its own adaptive 256-colour
    palette, as when Pillow saves a whole movie, but no frame is kept once written."""
    from PIL import GifImagePlugin, Image

    duration_ms = 1000.0 / fps
    with open(path, "wb") as stream:
        written = 0

        def append(rgb: np.ndarray) -> None:
            nonlocal written
            frame = Image.fromarray(np.ascontiguousarray(rgb)).convert(
                "P", palette=Image.Palette.ADAPTIVE
            )
            if written == 0:
                header, _ = GifImagePlugin.getheader(frame, info={"loop": 0})
                stream.write(b"".join(header))
            blocks = GifImagePlugin.getdata(
                frame, duration=duration_ms, include_color_table=written > 0
            )
            stream.write(b"".join(blocks))
            stream.flush()
            written += 1

        yield append
        stream.write(b";")  # the GIF trailer
