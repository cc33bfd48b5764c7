"""``volvis info``: what a volume file holds."""

from __future__ import annotations

import argparse
import json
import os
from typing import Any

from volvis.cli.arguments import add_command
from volvis.cli.errors import CliError
from volvis.cli.sources import add_source_arguments, describe_source, load_source
from volvis.io.common import format_bytes, format_dims
from volvis.io.omezarr import LEVEL_KEY, LEVELS_KEY
from volvis.model.memory import (
    MEMORY_BUDGET_ENV,
    MEMORY_BUDGET_FRACTION,
    SizeError,
    memory_budget_bytes,
)
from volvis.report.facts import volume_facts

INFO_EXAMPLES = """\
examples:
  volvis info pig8.fld
  volvis info headsq_vtk/quarter.nhdr --json
  volvis info tooth.raw --shape 103 94 161 --dtype uint8 --spacing 1 1 1
  volvis info --demo
  volvis info cells.ome.zarr --memory-budget 2GiB    (every level; which one the budget opens)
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
    lines += _memory_lines(facts)
    width = max(len(label) for label, _ in lines)
    return "\n".join(f"{label:<{width}}  {value}".rstrip() for label, value in lines)


def _short(value: Any, limit: int = 100) -> str:
    text = value if isinstance(value, str) else json.dumps(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _memory_lines(facts: dict[str, Any]) -> list[tuple[str, str]]:
    """The memory budget and where it comes from; the pyramid levels, the opened one marked."""
    budget = facts["memory_budget"]
    shown = (
        "unknown" if budget is None else f"{format_bytes(budget)} ({facts['memory_budget_from']})"
    )
    lines = [("memory budget", shown)]
    if "levels" in facts:
        lines.append(("levels", f"{len(facts['levels'])}, finest first"))
    for number, level in enumerate(facts.get("levels", [])):
        spacing = ", ".join(f"{s:g}" for s in level["spacing_xyz"])
        opened = "  ← opened" if level["opened"] else ""
        lines.append(
            (
                f"  level {number}",
                f"{format_dims(level['shape_xyz'])}, spacing {spacing}, {level['dtype']}, "
                f"{format_bytes(level['nbytes'])}{opened}",
            )
        )
    return lines


def memory_facts(args: argparse.Namespace, metadata: dict[str, Any]) -> dict[str, Any]:
    """The memory budget (bytes, None where unknown) and what set it; for a multiresolution
    source its levels (taken out of ``metadata``), each marked whether it was opened."""
    try:
        budget = memory_budget_bytes() if args.memory_budget is None else args.memory_budget
    except SizeError as error:
        raise CliError(str(error)) from None
    if args.memory_budget is not None:
        origin = "--memory-budget"
    elif os.environ.get(MEMORY_BUDGET_ENV, "").strip():
        origin = MEMORY_BUDGET_ENV
    else:
        origin = f"{MEMORY_BUDGET_FRACTION:.0%} of the physical memory"
    facts: dict[str, Any] = {"memory_budget": budget, "memory_budget_from": origin}
    levels = metadata.pop(LEVELS_KEY, None)
    if levels is not None:
        opened = metadata.get(LEVEL_KEY)
        facts["levels"] = [{**level, "opened": n == opened} for n, level in enumerate(levels)]
    return facts


def run_info(args: argparse.Namespace) -> int:
    """Print the facts of the volume, the memory budget and a multiresolution source's
    levels."""
    source = load_source(args)
    facts = volume_facts(source.volume, describe_source(source))
    facts |= memory_facts(args, facts["metadata"])
    print(json.dumps(facts) if args.json else format_facts(facts))
    return 0
