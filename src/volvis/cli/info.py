"""``volvis info``: what a volume file holds."""

from __future__ import annotations

import argparse
import json
from typing import Any

from volvis.cli.arguments import add_command
from volvis.cli.sources import add_source_arguments, describe_source, load_source
from volvis.report.facts import volume_facts

INFO_EXAMPLES = """\
examples:
  volvis info pig8.fld
  volvis info headsq_vtk/quarter.nhdr --json
  volvis info tooth.raw --shape 103 94 161 --dtype uint8 --spacing 1 1 1
  volvis info --demo
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``info`` subcommand."""
    parser = add_command(
        subparsers,
        "info",
        help="show a volume's format, dims, type, spacing, value range, size and digest",
        description="Read a volume and describe it.",
        epilog=INFO_EXAMPLES,
    )
    add_source_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")
    parser.set_defaults(handler=run_info)


def format_facts(facts: dict[str, Any]) -> str:
    """The facts as aligned ``label  value`` lines."""
    nx, ny, nz = facts["shape_xyz"]
    mib = facts["nbytes"] / 2**20
    lines = [
        ("source", facts["source"]),
        ("format", facts["format"]),
        ("dims (x, y, z)", f"{nx} × {ny} × {nz}  ({nx * ny * nz:,} voxels)"),
        ("dtype", facts["dtype"]),
        ("spacing (x, y, z)", ", ".join(f"{s:g}" for s in facts["spacing_xyz"])),
        ("origin (x, y, z)", ", ".join(f"{o:g}" for o in facts["origin_xyz"])),
        ("value range", f"{facts['min']:g} .. {facts['max']:g}"),
        ("size", f"{facts['nbytes']:,} bytes ({mib:.2f} MiB)"),
        ("sha256", facts["sha256"]),
    ]
    lines += [(f"  {key}", _short(value)) for key, value in facts["metadata"].items()]
    if facts["metadata"]:
        lines.insert(len(lines) - len(facts["metadata"]), ("metadata", ""))
    width = max(len(label) for label, _ in lines)
    return "\n".join(f"{label:<{width}}  {value}".rstrip() for label, value in lines)


def _short(value: Any, limit: int = 100) -> str:
    text = value if isinstance(value, str) else json.dumps(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def run_info(args: argparse.Namespace) -> int:
    """Print the facts of the volume."""
    source = load_source(args)
    facts = volume_facts(source.volume, describe_source(source))
    print(json.dumps(facts) if args.json else format_facts(facts))
    return 0
