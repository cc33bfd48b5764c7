"""The larger-than-memory benchmark end to end on a small volume: the synthetic data, its
conversion, a case in its own process, and the README table."""

from __future__ import annotations

import importlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"
SHAPE_XYZ = (96, 80, 112)


@pytest.fixture(scope="module")
def bench():
    sys.path.insert(0, str(BENCHMARKS))
    try:
        yield importlib.import_module("large_volume")
    finally:
        sys.path.remove(str(BENCHMARKS))


@pytest.fixture(scope="module")
def store(bench, tmp_path_factory):
    return bench.ensure_store(tmp_path_factory.mktemp("large"), SHAPE_XYZ)


def test_the_store_is_made_once_and_the_raw_file_removed(bench, store):
    path, facts = store
    assert path.is_dir() and not list(path.parent.glob("*.raw"))
    assert facts["seconds"] > 0 and facts["peak_rss"] > 0 and facts["curve"]
    again, kept = bench.ensure_store(path.parent, SHAPE_XYZ)  # reused, not made again
    assert again == path and kept["seconds"] == facts["seconds"]


def test_the_synthetic_volume_has_cells_in_a_body_on_an_empty_background(bench, store):
    from volvis.io import read_volume

    volume = read_volume(store[0])
    assert volume.shape_xyz == SHAPE_XYZ
    data = volume.data
    assert data[0, 0, 0] == 0 and data[-1, -1, -1] == 0  # outside the body
    centre = data[data.shape[0] // 2]
    assert 600 <= np.median(centre[centre > 0]) <= 1000 and centre.max() > 2000  # body, shells


def test_a_case_reads_bricks_under_a_small_budget(bench, store):
    case = bench.run_case(store[0], 4.0, 2, str(200_000), cold=True)
    first, again = case["frames"]
    assert case["held_level"] > 0 and first["level"] == again["level"] == 0
    assert first["bytes_read"] > 0 and first["parts_cast"] == again["parts_cast"] > 0
    assert case["peak_rss"] > 0 and case["curve"]
    report = {
        "convert": store[1], "cases": {"zoom 4": case}, "shape": list(SHAPE_XYZ),
        "machine": bench.machine(), "date": "2026-12-18",
    }  # fmt: skip
    table = bench.table(report)
    assert "| zoom 4 | 0 |" in table and "96×80×112 uint16" in table
    json.dumps(report)  # the --json file
