"""``volvis animate``: a turntable movie (MP4 through imageio-ffmpeg, GIF through Pillow)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator

import numpy as np

from volvis.cli.arguments import add_command, check_output
from volvis.cli.progress import ensure_gradient_for
from volvis.cli.sources import add_scene_source_arguments, scene_and_volume
from volvis.cli.view import add_view_arguments
from volvis.io.scenes import atomic_output
from volvis.model import RenderSettings, Volume

ANIMATE_EXAMPLES = """\
examples:
  volvis animate --demo --frames 72 -o spin.mp4
  volvis animate pig8.fld --scene pig.json --frames 36 --axis y -o pig.gif
  volvis animate --scene pig.json --axis x --fps 12 --size 320x320 -o tumble.gif

Frame i shows the camera turned by i * 360 / N degrees about the world axis, so the movie loops.
"""

AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``animate`` subcommand."""
    parser = add_command(
        subparsers,
        "animate",
        help="render a turntable movie (.mp4 or .gif)",
        description="Render N frames with the camera turned about a world axis through the "
        "volume centre and write them as an MP4 (H.264) or an animated GIF.",
        epilog=ANIMATE_EXAMPLES,
    )
    add_scene_source_arguments(parser, "scene JSON with the first frame's settings")
    parser.add_argument(
        "--frames", type=_positive, default=36, metavar="N", help="number of frames (default 36)"
    )
    parser.add_argument(
        "--axis", choices=sorted(AXES), default="y", help="world axis to turn about (default y)"
    )
    parser.add_argument("--fps", type=_positive, default=24, help="frames per second (default 24)")
    add_view_arguments(parser)
    parser.add_argument(
        "-o", "--output", required=True, metavar="OUT.mp4|OUT.gif", help="movie to write"
    )
    parser.set_defaults(handler=run_animate)


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def turntable(settings: RenderSettings, axis: str, frames: int) -> Iterator[RenderSettings]:
    """Each frame's settings: the camera turned by ``i * 360 / frames`` degrees about ``axis``."""
    for index in range(frames):
        camera = settings.camera.rotated(AXES[axis], index * 360.0 / frames)
        yield settings.model_copy(update={"camera": camera})


def _even(frame: np.ndarray) -> np.ndarray:
    """Pad a frame by repeating its last row / column so both sides are even (H.264 needs it)."""
    height, width = frame.shape[:2]
    return np.pad(frame, ((0, height % 2), (0, width % 2), (0, 0)), mode="edge")


def write_movie(
    path: str, volume: Volume, frames: Iterator[RenderSettings], count: int, fps: int
) -> None:
    """Render each frame and write the movie atomically (nothing is left if interrupted)."""
    import imageio.v2 as imageio_v2
    import imageio.v3 as imageio_v3
    from tqdm import tqdm

    from volvis.render import render

    gif = path.lower().endswith(".gif")
    bar = tqdm(
        frames,
        total=count,
        desc="frames",
        unit="frame",
        leave=False,
        disable=not sys.stderr.isatty(),
    )
    with atomic_output(path) as temp:
        if gif:
            writer = imageio_v3.imopen(temp, "w", plugin="pillow", extension=".gif")
        else:
            writer = imageio_v2.get_writer(
                temp, format="FFMPEG", fps=fps, codec="libx264", quality=8, macro_block_size=1
            )
        try:
            for settings in bar:
                rgb = render(volume, settings).rgba8()[..., :3]
                if gif:
                    writer.write(rgb, duration=1000.0 / fps, loop=0)
                else:
                    writer.append_data(_even(rgb))
        finally:
            writer.close()
            bar.close()


def run_animate(args: argparse.Namespace) -> int:
    """Render the turntable and write the movie."""
    check_output(args.output, (".mp4", ".gif"))
    source, settings = scene_and_volume(args)
    ensure_gradient_for(source.volume, settings)
    write_movie(
        args.output,
        source.volume,
        turntable(settings, args.axis, args.frames),
        args.frames,
        args.fps,
    )
    print(f"wrote {args.output} ({args.frames} frames about {args.axis}, {args.fps} fps)")
    return 0
