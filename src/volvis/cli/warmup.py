"""``volvis warmup``: compile the renderer's kernels now instead of on first use."""

from __future__ import annotations

import argparse
import time

from volvis.cli.arguments import add_command
from volvis.cli.progress import progress_bar

WARMUP_EXAMPLES = """\
examples:
  volvis warmup                 compile for uint8, int16, uint16 and float32 volumes
  volvis warmup --dtype uint32  also a less common voxel type
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``warmup`` subcommand."""
    parser = add_command(
        subparsers,
        "warmup",
        help="compile the render kernels ahead of time (tools/install.sh runs it)",
        description="Compile and cache every render kernel for the common voxel types, so the "
        "first frames of the desktop app and of `volvis render` do not wait for Numba.",
        epilog=WARMUP_EXAMPLES,
    )
    parser.add_argument(
        "--dtype",
        action="append",
        choices=["uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64"],
        help="voxel type to compile for (repeat; default: uint8, int16, uint16, float32)",
    )
    parser.set_defaults(handler=run_warmup)


def run_warmup(args: argparse.Namespace) -> int:
    """Render tiny volumes in every mode; Numba caches what it compiles."""
    from volvis.render.kernel_cache import cache_folder
    from volvis.render.warmup import COMMON_DTYPES, warm_up

    start = time.perf_counter()
    with progress_bar("compiling kernels") as update:
        renders = warm_up(tuple(args.dtype or COMMON_DTYPES), progress=update)
    elapsed_s = time.perf_counter() - start
    print(f"rendered {renders} warm-up frames in {elapsed_s:.0f} s; kernels cached in")
    print(f"  {cache_folder()}")
    return 0
