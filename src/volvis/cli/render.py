"""``volvis render`` and ``volvis rerender``: images that carry their scene, made again."""

from __future__ import annotations

import argparse

import numpy as np

from volvis.cli.arguments import add_command, check_output
from volvis.cli.cluster import add_cluster_arguments, cluster_client, where
from volvis.cli.progress import render_frame
from volvis.cli.sources import (
    add_scene_source_arguments,
    level_note,
    load_reference,
    require_recordable_path,
    scene_and_volume,
)
from volvis.cli.view import add_view_arguments
from volvis.io.png import read_png, read_png_scene, write_png
from volvis.model import RenderSettings
from volvis.model.scene import RenderBuild, Scene

RENDER_EXAMPLES = """\
examples:
  volvis render --demo -o demo.png
  volvis render pig8.fld --mode mip --azimuth 30 --elevation 15 -o pig-mip.png
  volvis render pig8.fld --scene pig.json --size 800x600 -o pig.png
  volvis render --scene pig.json -o again.png        (the scene's own volume, digest checked)
  volvis render tooth.raw --shape 103 94 161 --dtype uint8 --azimuth 90 --roll -90 \\
      --zoom 1.3 --set shading.enabled=true -o tooth.png      (the tooth upright, shaded)
  volvis render --demo --set 'tf1d.points=[{"value":60,"a":0},{"value":255,"a":0.8}]' -o tf.png
  volvis render ct-series/ --preset "CT: bone" --azimuth 90 -o bone.png   (`volvis presets list`)
  volvis render pig8.fld --workers 2 -o pig.png      (two worker processes, a sub-volume each)
  volvis render pig8.fld --scheduler tcp://10.0.0.5:8786 -o pig.png   (a Dask cluster)

Every PNG carries its scene in a text chunk: `volvis scene OUT.png` prints it and
`volvis rerender OUT.png -o AGAIN.png` renders it again and compares the pixels.
"""

RERENDER_EXAMPLES = """\
examples:
  volvis rerender pig.png -o pig-again.png
  volvis rerender pig.png -o pig-again.png --force    (render even if the volume changed)

The volume is looked for at the path stored in the scene, then beside IMG.png. The new pixels
are compared with IMG.png's own: the same build of volvis on the same CPU renders them bit for
bit; another build or CPU may differ by 1/255 in some pixels (docs/rendering.md). One line says
which held and whether IMG.png was rendered by the same build and CPU.

exit status: 0 when the new image is identical to IMG.png or within 1/255 of it; 1 when it
differs by more or cannot be compared (another size; the new image is written either way);
2 on an error (nothing is written).
"""

#: Exit status of ``volvis rerender`` when the new pixels differ from the image's by more than
#: one 8-bit level, or cannot be compared with them.
DIFFERS = 1
#: The largest difference per channel, in 8-bit levels, that another build or CPU may make.
TOLERANCE_LEVELS = 1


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
    add_cluster_arguments(parser)
    parser.add_argument("-o", "--output", required=True, metavar="OUT.png", help="image to write")
    parser.set_defaults(handler=run_render)

    parser = add_command(
        subparsers,
        "rerender",
        help="render the scene embedded in a volvis PNG again and compare the pixels",
        description="Read the scene embedded in IMG.png, load its volume (checking its SHA-256), "
        "render the same image again and say how its pixels compare with IMG.png's.",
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
    from volvis.render.build import current_build

    check_output(args.output, (".png",))
    require_recordable_path(args)
    source, settings = scene_and_volume(args)
    with cluster_client(args) as client:
        result = render_frame(source.volume, settings, client)
        place = where(client)
    scene = Scene(volume=source.reference, settings=settings, build=current_build())
    write_png(args.output, result.rgba8(), scene)
    note = level_note(source, result)
    described = f"{_describe(settings)}{note}, {result.elapsed_s:.2f} s{place}"
    print(f"wrote {args.output} ({described})")
    return 0


def run_rerender(args: argparse.Namespace) -> int:
    """Render the embedded scene of a PNG again and say how the pixels compare (the status is
    :data:`DIFFERS` beyond 1/255 or where they cannot be compared).

    The image's pixels are read first, so ``-o`` may name the image itself.
    """
    from volvis.render.build import current_build

    check_output(args.output, (".png",))
    scene = read_png_scene(args.image)
    original, _ = read_png(args.image)
    volume = load_reference(scene.volume, scene_path=args.image, force=args.force)
    pixels = render_frame(volume, scene.settings).rgba8()
    build = current_build()
    written = scene.model_copy(
        update={
            "volume": scene.volume.model_copy(update={"sha256": volume.sha256}),
            "build": build,
        }
    )
    write_png(args.output, pixels, written)
    comparison, status = _compare(pixels, original, args.image)
    print(
        f"wrote {args.output} ({_describe(scene.settings)}); {comparison} "
        f"({_compare_builds(scene.build, build)})"
    )
    return status


def _describe(settings: RenderSettings) -> str:
    return f"{settings.image.width}×{settings.image.height} {settings.mode.value}"


def _compare(pixels: np.ndarray, original: np.ndarray, name: str) -> tuple[str, int]:
    """A short sentence comparing the new pixels with the original image's, and the exit
    status it calls for."""
    if original.shape[:2] != pixels.shape[:2]:
        height, width = original.shape[:2]
        return (
            f"cannot compare with {name}: it is {width}×{height} pixels, the scene "
            f"{pixels.shape[1]}×{pixels.shape[0]}",
            DIFFERS,
        )
    channels = min(original.shape[2], pixels.shape[2], 3)
    difference = np.abs(pixels[..., :channels].astype(np.int16) - original[..., :channels])
    changed = int(np.count_nonzero(difference.max(axis=2)))
    if changed == 0:
        return f"identical to {name}: bit for bit", 0
    largest = int(difference.max())
    counted = f"largest difference {largest}/255 in {changed} pixel{'s' if changed > 1 else ''}"
    if largest <= TOLERANCE_LEVELS:
        return f"differs from {name}: {counted}, within 1/255", 0
    return (
        f"differs from {name}: {counted}, beyond the 1/255 that builds and CPUs may differ by",
        DIFFERS,
    )


def _compare_builds(recorded: RenderBuild | None, current: RenderBuild) -> str:
    """Whether the image's recorded build is this one, and what differs if not."""
    if recorded is None:
        return "the image does not record its build: an older volvis wrote it"
    if recorded == current:
        return "same build and CPU"
    now = current.model_dump()
    changes = [
        f"{field} {value} → {now[field]}"
        for field, value in recorded.model_dump().items()
        if value != now[field]
    ]
    return f"another build or CPU: {', '.join(changes)}"
