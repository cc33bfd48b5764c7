"""``volvis explore``: the specification's data exploration as an HTML report."""

from __future__ import annotations

import argparse

from volvis.cli.arguments import add_command, check_output_folder, whole_number
from volvis.cli.cluster import add_cluster_arguments, cluster_client, where
from volvis.cli.errors import CliError
from volvis.cli.progress import ensure_gradient, progress_bar
from volvis.cli.sources import add_source_arguments, load_source, require_recordable_path
from volvis.cli.view import add_view_arguments, apply_assignments, view_assignments
from volvis.document import first_settings

EXPLORE_EXAMPLES = """\
examples:
  volvis explore pig8.fld -o pig-report           (then open pig-report/index.html)
  volvis explore --demo --size 384x384 --azimuth 30 --elevation 20 -o demo-report
  volvis explore tooth.raw --shape 103 94 161 --dtype uint8 --repeats 9 -o tooth-report
  volvis explore pig8.fld --workers 2 -o pig-report       (full frames on 2 worker processes)

The report holds the slicer, MIP, compositing, 2-D TF and shaded 2-D TF images (each also as a
PNG carrying its scene), the volume's metadata and histograms with the automatic transfer
functions drawn on them, and the specification's Table 4.1 with measured frame times.
"""


#: The most timed frames per technique and kind ``--repeats`` takes.
MAX_REPEATS = 1000


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``explore`` subcommand."""
    parser = add_command(
        subparsers,
        "explore",
        help="write an HTML report of every technique on a volume, with measured timings",
        description="Explore a volume the way the specification does (§3): render every "
        "technique from automatic transfer functions, time it, and write one HTML page.",
        epilog=EXPLORE_EXAMPLES,
    )
    add_source_arguments(parser)
    add_view_arguments(parser, with_mode=False, with_preset=False)
    parser.add_argument(
        "--repeats",
        type=whole_number,
        default=5,
        metavar="N",
        help="timed frames per technique and kind (default 5)",
    )
    add_cluster_arguments(parser)
    parser.add_argument(
        "-o", "--output", required=True, metavar="DIR", help="folder to write index.html to"
    )
    parser.set_defaults(handler=run_explore)


def run_explore(args: argparse.Namespace) -> int:
    """Explore the volume and write the report."""
    from volvis.report.explore import explore, write_report

    if not 1 <= args.repeats <= MAX_REPEATS:
        raise CliError(
            f"--repeats must be at least 1 and at most {MAX_REPEATS:,}, got {args.repeats}"
        )
    check_output_folder(args.output)
    require_recordable_path(args)
    assignments = view_assignments(args)
    source = load_source(args)
    ensure_gradient(source.volume)
    base = apply_assignments(first_settings(source.volume), assignments)
    with cluster_client(args) as client, progress_bar("exploring") as update:
        exploration = explore(
            source.volume, source.reference, base, repeats=args.repeats, progress=update,
            cluster=client,
        )  # fmt: skip
        place = where(client)
    page = write_report(exploration, args.output)
    print(f"wrote {page}{place}")
    return 0
