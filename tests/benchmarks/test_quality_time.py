"""The quality-per-time benchmark's arithmetic and table (no VTK, no rendering)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@pytest.fixture(scope="module")
def bench():
    """``benchmarks/quality_time.py`` (it imports ``render_vs_vtk`` beside it)."""
    sys.path.insert(0, str(BENCHMARKS))
    try:
        yield importlib.import_module("quality_time")
    finally:
        sys.path.remove(str(BENCHMARKS))


def _record(bench) -> dict:
    """A made-up volume: point sampling reaches 40 dB only at step 0.25, pre-integration at 1."""
    psnr = {"point": (20, 30, 35, 38, 41), "pre-integrated": (22, 36, 44, 50, 55), "vtk": (0,) * 5}
    seconds = {"point": (1, 2, 4, 8, 16), "pre-integrated": (1.5, 3, 6, 12, 24), "vtk": (1,) * 5}
    return {
        "dataset": "made-up",
        "steps": {
            str(step): {
                m: {"s": seconds[m][i] / 1000, "psnr_db": psnr[m][i]} for m in bench.METHODS
            }
            for i, step in enumerate(bench.STEPS)
        },
    }


def test_time_to_a_psnr_is_the_quickest_step_that_reaches_it(bench):
    record = _record(bench)
    assert bench.time_to(record, "point", 40.0) == pytest.approx(0.016)
    assert bench.time_to(record, "pre-integrated", 40.0) == pytest.approx(0.006)
    assert bench.time_to(record, "pre-integrated", 36.0) == pytest.approx(0.003)
    assert bench.time_to(record, "vtk", 40.0) is None


def test_the_table_shows_each_cell_as_point_pre_integrated_vtk(bench):
    lines = bench.table([_record(bench)]).splitlines()
    assert lines[0].startswith("| data | dB at step 2 | dB at step 1 | ms to 35 dB |")
    assert lines[2] == (
        "| made-up | 30.0 / 36.0 / 0.0 | 35.0 / 44.0 / 0.0 | 4 / 3 / – | 16 / 6 / – | – / 12 / – |"
    )
