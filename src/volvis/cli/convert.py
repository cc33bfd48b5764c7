"""``volvis convert``: a volume (any supported format, a DICOM or TIFF series) to an OME-Zarr
pyramid."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from volvis.cli.arguments import add_command, positive_int
from volvis.cli.errors import CliError
from volvis.cli.progress import progress_bar
from volvis.cli.sources import add_source_arguments, describe_source, load_source
from volvis.io.common import format_bytes, format_dims, mapped_reads
from volvis.io.omezarr_write import CHUNK_VOXELS, StoreWriteError, pyramid_shapes, write_omezarr

CONVERT_EXAMPLES = """\
examples:
  volvis convert pig8.fld pig8.ome.zarr
  volvis convert pancreas_ct_dicom/ torso.ome.zarr --chunk 128
  volvis convert tooth.raw tooth.ome.zarr --shape 103 94 161 --dtype uint8
  volvis info torso.ome.zarr                   (its levels)
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``convert`` subcommand."""
    parser = add_command(
        subparsers,
        "convert",
        help="write a volume as an OME-Zarr pyramid (chunked, compressed, halved levels)",
        description=(
            "Read a volume and write it as a new OME-Zarr image (NGFF 0.5): level 0 the voxels, "
            "each next level the one before halved (2×2×2 means) until it fits a chunk, chunk "
            "by chunk. The store appears only when complete. Uncompressed raw, MetaImage, .npy "
            "and TIFF files are mapped from disk, and DICOM series, TIFF slices and compressed "
            "TIFF are decoded slice by slice into a temporary file ($TMPDIR): they stream "
            "through whatever their size; other inputs are read whole and must fit in memory."
        ),
        epilog=CONVERT_EXAMPLES,
    )
    add_source_arguments(parser)
    parser.add_argument("output", metavar="OUTPUT", help="the new store's folder (*.ome.zarr)")
    parser.add_argument(
        "--chunk",
        type=lambda text: positive_int(text, 1024),
        default=CHUNK_VOXELS,
        metavar="N",
        help=f"edge of the cubic chunks, voxels (default {CHUNK_VOXELS})",
    )
    parser.set_defaults(handler=run_convert)


def _stored_bytes(folder: Path) -> int:
    """Bytes of the files under ``folder`` (one directory listed at a time: a store of a large
    volume holds a file per chunk)."""
    return sum(
        os.stat(os.path.join(root, name)).st_size
        for root, _dirs, files in os.walk(folder)
        for name in files
    )


def run_convert(args: argparse.Namespace) -> int:
    """Write the store and say what it holds."""
    output = Path(args.output)
    if output.exists():
        raise CliError(f"{output}: already exists; choose another name or remove it first")
    with mapped_reads():
        source = load_source(args)
    volume = source.volume
    try:
        with progress_bar(f"writing {output.name}") as update:
            write_omezarr(volume, output, chunk=args.chunk, progress=update)
    except StoreWriteError as error:
        raise CliError(str(error)) from None
    shapes = pyramid_shapes(volume.data.shape, args.chunk)
    levels = ", ".join(format_dims(shape[::-1]) for shape in shapes)
    stored = _stored_bytes(output)
    print(
        f"wrote {output} from {describe_source(source)}: {len(shapes)} levels ({levels}), "
        f"{volume.data.dtype}, {format_bytes(stored)} on disk"
    )
    return 0
