"""``volvis animate``: a turntable movie (MP4 through imageio-ffmpeg, GIF through Pillow)."""

from __future__ import annotations

import argparse

from volvis.cli.arguments import add_command, at_most, check_output
from volvis.cli.cluster import add_cluster_arguments, cluster_client, where
from volvis.cli.errors import sigterm_interrupts
from volvis.cli.progress import ensure_gradient_for, progress_bar
from volvis.cli.sources import add_scene_source_arguments, scene_and_volume
from volvis.cli.view import add_view_arguments
from volvis.interaction.camera_paths import AXES, turntable
from volvis.report.movie import MOVIE_FORMATS, write_movie

ANIMATE_EXAMPLES = """\
examples:
  volvis animate --demo --frames 72 -o spin.mp4
  volvis animate pig8.fld --scene pig.json --frames 36 --axis y -o pig.gif
  volvis animate --scene pig.json --axis x --fps 12 --size 320x320 -o tumble.gif
  volvis animate pig8.fld --workers 2 -o pig.mp4     (each frame cast on two worker processes)

Frame i shows the camera turned by i * 360 / N degrees about the world axis, so the movie loops.
"""


#: The most frames ``--frames`` takes (over an hour at 24 frames per second).
MAX_FRAMES = 100_000
#: The most frames per second ``--fps`` takes (a GIF shows at most 100).
MAX_FPS = 240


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
        "--frames",
        type=at_most(MAX_FRAMES),
        default=36,
        metavar="N",
        help="number of frames (default 36)",
    )
    parser.add_argument(
        "--axis", choices=sorted(AXES), default="y", help="world axis to turn about (default y)"
    )
    parser.add_argument(
        "--fps", type=at_most(MAX_FPS), default=24, help="frames per second (default 24)"
    )
    add_view_arguments(parser)
    add_cluster_arguments(parser)
    parser.add_argument(
        "-o", "--output", required=True, metavar="OUT.mp4|OUT.gif", help="movie to write"
    )
    parser.set_defaults(handler=run_animate)


def run_animate(args: argparse.Namespace) -> int:
    """Render the turntable and write the movie, frame by frame; Ctrl+C or SIGTERM leaves no
    file behind."""
    check_output(args.output, tuple(MOVIE_FORMATS))
    source, settings = scene_and_volume(args)
    with cluster_client(args) as client:
        if client is None:
            ensure_gradient_for(source.volume, settings)
        with sigterm_interrupts(), progress_bar("frames") as update:
            write_movie(
                args.output,
                source.volume,
                turntable(settings, args.axis, args.frames),
                args.fps,
                progress=update,
                cluster=client,
            )
        place = where(client)
    print(f"wrote {args.output} ({args.frames} frames about {args.axis}, {args.fps} fps{place})")
    return 0
