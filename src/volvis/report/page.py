"""The exploration report as one self-contained HTML page (images inline as base64 PNG)."""

from __future__ import annotations

import base64
from collections.abc import Iterable
from html import escape

from volvis.analysis.materials import material_histogram
from volvis.report.plots import histogram_svg, joint_histogram_svg
from volvis.report.results import RATING_COLUMNS, TECHNIQUES, Exploration, Result

_STYLE = """
body { font-family: sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
td.measured { font-weight: bold; text-align: right; white-space: nowrap; }
figure { display: inline-block; margin: 0 1em 1.5em 0; vertical-align: top; max-width: 540px; }
figure img { max-width: 100%; border: 1px solid #ccc; background: #000; }
pre { background: #f7f7f7; padding: 0.5em; max-height: 24em; overflow: auto; font-size: 0.8em; }
.note { color: #555; font-size: 0.9em; }
"""


def _table(rows: Iterable[tuple[str, str]], table_id: str) -> str:
    body = "".join(f"<tr><th>{escape(k)}</th><td>{escape(v)}</td></tr>" for k, v in rows)
    return f'<table id="{table_id}">{body}</table>'


def _metadata_rows(facts: dict) -> list[tuple[str, str]]:
    nx, ny, nz = facts["shape_xyz"]
    rows = [
        ("source", facts["source"]),
        ("format", facts["format"]),
        ("dims (x, y, z)", f"{nx} × {ny} × {nz}"),
        ("dtype", facts["dtype"]),
        ("spacing (x, y, z)", ", ".join(f"{s:g}" for s in facts["spacing_xyz"])),
        ("value range", f"{facts['min']:g} .. {facts['max']:g}"),
        ("size", f"{facts['nbytes']:,} bytes ({facts['nbytes'] / 2**20:.2f} MiB)"),
        ("sha256", facts["sha256"]),
    ]
    return rows + [(key, str(value)) for key, value in facts["metadata"].items()]


def _materials_table(exploration: Exploration) -> str:
    header = "<tr><th>peak value</th><th>from</th><th>to</th><th>voxels</th></tr>"
    rows = "".join(
        f"<tr><td>{m.value:g}</td><td>{m.low:g}</td><td>{m.high:g}</td><td>{m.voxels:,}</td></tr>"
        for m in exploration.materials
    )
    return f'<table id="materials">{header}{rows}</table>'


def _figure(result: Result) -> str:
    key = result.technique.key
    uri = "data:image/png;base64," + base64.b64encode(result.png).decode("ascii")
    scene_json = escape(result.scene.to_json())
    return (
        f'<figure id="image-{key}"><img data-technique="{key}" '
        f'alt="{escape(result.technique.title)}" '
        f'src="{uri}"><figcaption><b>{escape(result.technique.title)}</b>. '
        f'{escape(result.technique.description)} File: <a href="{key}.png">{key}.png</a> '
        f"(<code>volvis rerender {key}.png -o again.png</code> renders it again).</figcaption>"
        f'<details><summary>scene JSON</summary><pre class="scene" data-technique="{key}">'
        f"{scene_json}</pre></details></figure>"
    )


def _measured_cell(seconds: float, kind: str) -> str:
    milliseconds = 1000.0 * seconds
    rate = f"{1.0 / seconds:.1f} fps" if seconds > 0 else "—"
    return (
        f'<td class="measured" data-kind="{kind}" data-ms="{milliseconds:.3f}">'
        f"{milliseconds:.1f} ms ({rate})</td>"
    )


def _timing_table(exploration: Exploration) -> str:
    k = exploration.results[0].timing.interactive_factor if exploration.results else 3
    repeats = len(exploration.results[0].timing.full_s) if exploration.results else 0
    header = (
        "<tr><th>Technique</th>"
        + "".join(f"<th>{escape(c)}</th>" for c in RATING_COLUMNS[:3])
        + "<th>Responsiveness (specification)</th>"
        + "<th>Full frame, measured median</th>"
        + f"<th>Interactive frame (k = {k}), measured median</th>"
        + f"<th>{escape(RATING_COLUMNS[4])}</th></tr>"
    )
    rows = []
    for result in exploration.results:
        ratings = result.technique.ratings or ("—",) * 5
        rows.append(
            f'<tr data-technique="{result.technique.key}"><th>{escape(result.technique.title)}</th>'
            + "".join(f"<td>{escape(r)}</td>" for r in ratings[:4])
            + _measured_cell(result.timing.median_full_s, "full")
            + _measured_cell(result.timing.median_interactive_s, "interactive")
            + f"<td>{escape(ratings[4])}</td></tr>"
        )
    width, height = _image_size(exploration)
    note = (
        f'<p class="note">Medians of {repeats} frames each at {width}×{height} pixels after one '
        "warm-up frame (Numba compilation and derived-data caches excluded), on the machine "
        'below. The specification\'s table calls the slicer "Scanner"; its responsiveness '
        "ratings are shown beside the measurements. The shaded 2-D TF has no row there.</p>"
    )
    return f'<table id="table-4-1">{header}{"".join(rows)}</table>{note}'


def _image_size(exploration: Exploration) -> tuple[int, int]:
    if not exploration.results:
        return (0, 0)
    image = exploration.results[0].scene.settings.image
    return image.width, image.height


def render_page(exploration: Exploration) -> str:
    """The whole report as HTML text."""
    by_key = {r.technique.key: r for r in exploration.results}
    composite, tf2d = by_key.get("composite"), by_key.get("tf2d")
    histogram = histogram_svg(
        exploration.counts,
        exploration.edges,
        flat=(material_histogram(exploration.joint), exploration.joint.value_edges),
        tf1d=composite.scene.settings.tf1d if composite else None,
        materials=exploration.materials,
    )
    joint = joint_histogram_svg(exploration.joint, tf2d=tf2d.scene.settings.tf2d if tf2d else None)
    title = f"volvis exploration: {exploration.facts['source']}"
    figures = "".join(_figure(by_key[t.key]) for t in TECHNIQUES if t.key in by_key)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{escape(title)}</title>
<style>{_STYLE}</style></head><body>
<h1>{escape(title)}</h1>
<p class="note">The data exploration of the VolVis specification (§3) made automatically: each
technique's image from defaults placed on the histograms, each image's scene, and Table 4.1 with
its responsiveness column measured on this machine.</p>
<h2>Volume</h2>
{_table(_metadata_rows(exploration.facts), "metadata")}
<h2>Histograms</h2>
<h3>Values, with the automatic 1-D transfer function (opacity) and the materials found</h3>
<p class="note">Light: every voxel; dark: the flat voxels (lowest tenth of the gradient axis),
whose peaks are the materials (dashed). The 1-D TF puts a tent on each material but the first
(the background) and keeps the densest one up to the maximum.</p>
<figure id="histogram">{histogram}</figure>
{_materials_table(exploration)}
<h3>Value × gradient magnitude, with the automatic 2-D TF's triangle widgets</h3>
<p class="note">A boundary between two materials draws an arch between their values; each
widget sits on the top of the arch between neighbouring materials (log density).</p>
<figure id="joint-histogram">{joint}</figure>
<h2>Images</h2>
{figures}
<h2>Table 4.1, with responsiveness measured</h2>
{_timing_table(exploration)}
<h2>Machine</h2>
{_table(exploration.machine.items(), "machine")}
</body></html>
"""
