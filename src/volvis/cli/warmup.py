"""``volvis warmup``: compile the renderer's kernels now instead of on first use."""

from __future__ import annotations

import argparse
import time

from volvis.cli.arguments import add_command, positive_int
from volvis.model.settings import RenderMode

WARMUP_EXAMPLES = """\
examples:
  volvis warmup                    every technique (76 s on 2 cores)
  volvis warmup --mode composite   only what the app's first frame needs
  volvis warmup --jobs 1           in this process only
"""

#: Every voxel type a volume may have (the kernels read the rarer ones as a wider type).
VOXEL_TYPES = ("uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``warmup`` subcommand."""
    parser = add_command(
        subparsers,
        "warmup",
        help="compile the render kernels ahead of time (tools/install.sh runs it)",
        description="Compile and cache every render kernel for every voxel type, so the first "
        "frames of the desktop app and of `volvis render` do not wait for Numba. One line is "
        "printed per kernel and voxel type as it is done.",
        epilog=WARMUP_EXAMPLES,
    )
    parser.add_argument(
        "--dtype",
        action="append",
        choices=VOXEL_TYPES,
        help="voxel type to compile for (repeat; default: all)",
    )
    parser.add_argument(
        "--mode",
        action="append",
        choices=[str(mode) for mode in RenderMode],
        help="technique to compile (repeat; default: all)",
    )
    parser.add_argument(
        "--jobs",
        type=positive_int,
        default=None,
        metavar="N",
        help="compile on N processes at once (default: one per core)",
    )
    parser.set_defaults(handler=run_warmup)


def run_warmup(args: argparse.Namespace) -> int:
    """Render tiny volumes in every mode; Numba caches what it compiles."""
    from volvis.render.kernel_cache import cache_folder
    from volvis.render.warmup import Compiled, warm_up

    def report(compiled: Compiled, fraction: float) -> None:
        modes = ", ".join(str(mode) for mode in compiled.modes)
        print(
            f"  {fraction:4.0%}  {modes} for {compiled.dtype}: {compiled.elapsed_s:.1f} s",
            flush=True,
        )

    start = time.perf_counter()
    print("compiling the render kernels (once; cached for later runs)", flush=True)
    modes = tuple(RenderMode(mode) for mode in args.mode) if args.mode else None
    renders = warm_up(
        tuple(args.dtype or VOXEL_TYPES), report=report, processes=args.jobs, modes=modes
    )
    elapsed_s = time.perf_counter() - start
    print(f"rendered {renders} warm-up frames in {elapsed_s:.0f} s; kernels cached in")
    print(f"  {cache_folder()}")
    return 0
