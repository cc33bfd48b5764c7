"""The benchmark README's results section is written from the benchmark's JSON (no VTK needed)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


@pytest.fixture(scope="module")
def bench():
    """``benchmarks/render_vs_vtk.py`` as a module (it imports VTK only to run)."""
    spec = importlib.util.spec_from_file_location("render_vs_vtk", BENCHMARKS / "render_vs_vtk.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


#: The results of one recorded full run (2026-12-13), whose section the first test knows.
RECORDED_RUN = (
    Path(__file__).resolve().parents[1] / "data" / "benchmarks" / ("render_vs_vtk-2026-12-13.json")
)


@pytest.fixture(scope="module")
def report(bench) -> dict:
    """The committed results of the last full run."""
    return json.loads(bench.RESULTS_JSON.read_text())


@pytest.fixture(scope="module")
def recorded() -> dict:
    """The results of the recorded run (the latest run's figures change with every run)."""
    return json.loads(RECORDED_RUN.read_text())


def test_the_section_holds_the_run_the_table_and_the_extra_lines(bench, recorded):
    report = recorded
    section = bench.results_section(report)
    words = " ".join(section.split())
    assert section.startswith(f"{report['machine']['date']}: 7 timed frames per mode at 512²")
    assert "Numba 0.68.1 (2 threads), VTK 9.7.2 (mapper 2 threads, vtkEGLRenderWindow)" in words
    # the recorded run predates the per-core column: it shows "–" there
    assert "| pig8 | mip | 0.039 | 0.089 | 2.28× | 139.6 | – | 44.5 | 50.0 | 0.9 % |" in section
    assert "| demo | tf2d+shading | 0.015 | – | – | 40.3 | – | – | – | – |" in section
    assert "- gradient volume of pig8: 0.117 s warm" in section
    assert "- first render in a new process" in section
    assert max(len(line) for line in section.splitlines() if not line.startswith("|")) <= 100


def test_only_the_marked_section_is_replaced(bench, report):
    readme = f"# Title\n\nbefore\n{bench.RESULTS_BEGIN}\nold figures\n{bench.RESULTS_END}\nafter\n"
    updated = bench.with_results(readme, report)
    assert updated.startswith(f"# Title\n\nbefore\n{bench.RESULTS_BEGIN}\n\n")
    assert updated.endswith(f"\n\n{bench.RESULTS_END}\nafter\n")
    assert "old figures" not in updated and bench.results_section(report) in updated
    assert bench.with_results(updated, report) == updated
    with pytest.raises(ValueError, match="results:begin"):
        bench.with_results("# no markers\n", report)


def test_the_committed_readme_shows_the_committed_results(bench, report):
    readme = bench.README.read_text(encoding="utf-8")
    assert bench.with_results(readme, report) == readme, (
        "run `python benchmarks/render_vs_vtk.py --update-readme`"
    )
    assert len(readme.splitlines()) < 200  # six volumes × six modes in the first table
