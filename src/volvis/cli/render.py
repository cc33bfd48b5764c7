"""``volvis render`` and ``volvis rerender``: images that carry their scene, made again."""

from __future__ import annotations

import argparse

import numpy as np

from volvis.cli.common import (
    add_command,
    add_scene_source_arguments,
    add_view_arguments,
    check_output,
    load_reference,
    render_frame,
    scene_and_volume,
)
from volvis.io.png import read_png, read_png_scene, write_png
from volvis.model import RenderSettings
from volvis.model.scene import Scene

RENDER_EXAMPLES = """\
examples:
  volvis render --demo -o demo.png
  volvis render pig8.fld --mode mip --azimuth 30 --elevation 15 -o pig-mip.png
  volvis render pig8.fld --scene pig.json --size 800x600 -o pig.png
  volvis render --scene pig.json -o again.png        (the scene's own volume, digest checked)
  volvis render tooth.raw --shape 103 94 161 --dtype uint8 --mode composite \\
      --set shading.enabled=true --set image.background=[0,0,0.2] -o tooth.png
  volvis render --demo --set 'tf1d.points=[{"value":60,"a":0},{"value":255,"a":0.8}]' -o tf.png

Every PNG carries its scene in a text chunk: `volvis scene OUT.png` prints it and
`volvis rerender OUT.png -o AGAIN.png` renders the same pixels again.
"""

RERENDER_EXAMPLES = """\
examples:
  volvis rerender pig.png -o pig-again.png
  volvis rerender pig.png -o pig-again.png --force    (render even if the volume changed)

The volume is looked for at the path stored in the scene, then beside IMG.png.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``render`` and ``rerender`` subcommands."""
    parser = add_command(
        subparsers,
        "render",
        help="render one image to a PNG that carries its scene",
        description="Render a volume to a PNG. Settings start from the scene file (--scene) or "
        "the volume's defaults, then the view options apply.",
        epilog=RENDER_EXAMPLES,
    )
    add_scene_source_arguments(parser, "scene JSON to start from (see `volvis defaults`)")
    add_view_arguments(parser)
    parser.add_argument("-o", "--output", required=True, metavar="OUT.png", help="image to write")
    parser.set_defaults(handler=run_render)

    parser = add_command(
        subparsers,
        "rerender",
        help="render the scene embedded in a volvis PNG again, bit for bit",
        description="Read the scene embedded in IMG.png, load its volume (checking its SHA-256) "
        "and render the same image again.",
        epilog=RERENDER_EXAMPLES,
    )
    parser.add_argument("image", metavar="IMG.png", help="a PNG written by volvis")
    parser.add_argument("-o", "--output", required=True, metavar="OUT.png", help="image to write")
    parser.add_argument(
        "--force", action="store_true", help="warn instead of failing on a digest mismatch"
    )
    parser.set_defaults(handler=run_rerender)


def run_render(args: argparse.Namespace) -> int:
    """Render and write the PNG with its scene."""
    check_output(args.output, (".png",))
    source, settings = scene_and_volume(args)
    result = render_frame(source.volume, settings)
    write_png(args.output, result.rgba8(), Scene(volume=source.reference, settings=settings))
    print(f"wrote {args.output} ({_describe(settings)}, {result.elapsed_s:.2f} s)")
    return 0


def run_rerender(args: argparse.Namespace) -> int:
    """Render the embedded scene of a PNG again and say whether the pixels are the same."""
    check_output(args.output, (".png",))
    scene = read_png_scene(args.image)
    volume = load_reference(scene.volume, scene_path=args.image, force=args.force)
    pixels = render_frame(volume, scene.settings).rgba8()
    written = scene.model_copy(
        update={"volume": scene.volume.model_copy(update={"sha256": volume.sha256})}
    )
    write_png(args.output, pixels, written)
    original, _ = read_png(args.image)
    comparison = _compare(pixels, original, args.image)
    print(f"wrote {args.output} ({_describe(scene.settings)}): {comparison}")
    return 0


def _describe(settings: RenderSettings) -> str:
    return f"{settings.image.width}×{settings.image.height} {settings.mode.value}"


def _compare(pixels: np.ndarray, original: np.ndarray, name: str) -> str:
    """A short sentence comparing the new pixels with the original image's."""
    if original.shape[:2] != pixels.shape[:2]:
        return f"size differs from {name} ({original.shape[1]}×{original.shape[0]})"
    channels = min(original.shape[2], pixels.shape[2], 3)
    difference = np.abs(pixels[..., :channels].astype(np.int16) - original[..., :channels])
    changed = int(np.count_nonzero(difference.max(axis=2)))
    if changed == 0:
        return f"pixels identical to {name}"
    return f"{changed} pixels differ from {name} (largest difference {int(difference.max())}/255)"
