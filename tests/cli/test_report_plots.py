"""The report's histogram plots: round ticks, clipped shapes, SVG with the TFs drawn."""

from __future__ import annotations

import pytest

from volvis.analysis.auto_tf import auto_tf1d, auto_tf2d
from volvis.analysis.histograms import joint_histogram
from volvis.analysis.materials import volume_materials
from volvis.data import sphere
from volvis.report.plots import clip_polygon, histogram_svg, joint_histogram_svg, nice_ticks


def test_nice_ticks_are_round_and_inside():
    assert nice_ticks(0, 255) == [0, 50, 100, 150, 200, 250]
    assert nice_ticks(-1000, 3000, 5) == [-1000, 0, 1000, 2000, 3000]
    assert nice_ticks(0.0, 0.8, 4) == pytest.approx([0.0, 0.25, 0.5, 0.75])


def test_polygons_are_clipped_to_the_plot():
    clipped = clip_polygon([(-10.0, 5.0), (20.0, 5.0), (5.0, 30.0)], (0.0, 0.0, 10.0, 10.0))
    xs, ys = zip(*clipped, strict=True)
    assert min(xs) == 0.0 and max(xs) == 10.0 and min(ys) == 5.0 and max(ys) == 10.0
    assert clip_polygon([(20.0, 20.0), (30.0, 20.0), (25.0, 30.0)], (0.0, 0.0, 10.0, 10.0)) == []


def test_plots_are_svg_with_the_transfer_functions_drawn():
    volume = sphere(24)
    counts, edges = volume.histogram()
    tf1d = auto_tf1d(volume)
    svg = histogram_svg(counts, edges, tf1d=tf1d, materials=volume_materials(volume))
    assert svg.startswith("<svg") and svg.endswith("</svg>")
    assert svg.count("<circle") == len(tf1d.points)
    tf2d = auto_tf2d(volume)
    joint_svg = joint_histogram_svg(joint_histogram(volume), tf2d=tf2d)
    assert joint_svg.count("<polygon") == len(tf2d.widgets)
    assert 'href="data:image/png;base64,' in joint_svg
