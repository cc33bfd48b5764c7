"""``volvis`` on OME-Zarr images: ``info`` lists the levels and the memory budget,
``--memory-budget`` and ``--level`` choose a level, and a rendered scene keeps it."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from tests.cli.conftest import SIZE, blob
from tests.io.ngff_stores import pyramid, write_ngff

from volvis.model.memory import MEMORY_BUDGET_ENV

#: The voxels of the store and the bytes of each of its three levels.
VOXELS = blob()
LEVEL_BYTES = [level.nbytes for level in pyramid(VOXELS, "zyx", 3)]


@pytest.fixture
def ome_zarr(tmp_path: Path) -> Path:
    """A three-level NGFF 0.5 image of the blob, anisotropic, in micrometres."""
    return write_ngff(
        tmp_path / "blob.ome.zarr", VOXELS, scale=(1.5, 1.0, 1.0), translation=(0, 2, 4)
    )


def test_info_lists_every_level_and_the_budget(volvis, ome_zarr):
    outcome = volvis("info", ome_zarr, "--memory-budget", "1GiB")
    assert outcome.code == 0, outcome.err
    lines = outcome.out.splitlines()
    assert any(
        line.split() == ["memory", "budget", "1.0", "GiB", "(--memory-budget)"] for line in lines
    )
    assert any("levels" in line and "3, finest first" in line for line in lines)
    level0 = next(line for line in lines if line.strip().startswith("level 0"))
    assert "22×18×14, spacing 1, 1, 1.5, uint8" in level0 and "← opened" in level0
    assert "ome_zarr_levels" not in outcome.out  # shown as the levels, not as metadata


def test_info_json_has_the_levels_finest_first(volvis, ome_zarr):
    facts = json.loads(volvis("info", ome_zarr, "--json").out)
    assert [level["shape_xyz"] for level in facts["levels"]] == [
        [22, 18, 14],
        [11, 9, 7],
        [6, 5, 4],
    ]
    assert [level["opened"] for level in facts["levels"]] == [True, False, False]
    assert [level["nbytes"] for level in facts["levels"]] == LEVEL_BYTES
    assert facts["memory_budget"] > 0
    assert facts["metadata"]["spacing_unit"] == "µm"


def test_info_of_any_volume_shows_the_budget(volvis, npy_volume, monkeypatch):
    monkeypatch.setenv(MEMORY_BUDGET_ENV, "3GiB")
    outcome = volvis("info", npy_volume)
    assert outcome.code == 0
    assert f"3.0 GiB ({MEMORY_BUDGET_ENV})" in outcome.out
    assert "levels" not in json.loads(volvis("info", npy_volume, "--json").out)


def test_a_smaller_budget_holds_an_overview_in_memory(volvis, ome_zarr):
    outcome = volvis("info", ome_zarr, "--memory-budget", str(LEVEL_BYTES[0] - 1), "--json")
    assert outcome.code == 0
    facts = json.loads(outcome.out)
    assert facts["shape_xyz"] == [11, 9, 7]
    assert [level["opened"] for level in facts["levels"]] == [False, True, False]
    assert outcome.err == ""


@pytest.mark.parametrize(("level", "shape"), [("2", [6, 5, 4]), ("auto", [22, 18, 14])])
def test_level_picks_a_level(volvis, ome_zarr, level, shape):
    facts = json.loads(volvis("info", ome_zarr, "--level", level, "--json").out)
    assert facts["shape_xyz"] == shape


@pytest.mark.parametrize(
    ("argv", "problem"),
    [
        (["--memory-budget", "lots"], "argument --memory-budget: 'lots' is not a size"),
        (["--memory-budget", "0"], "argument --memory-budget: '0' must be a size from 1 byte"),
        (["--memory-budget", "4 GiBs"], "unknown unit 'GiBs'"),
        (["--level", "x"], "argument --level: expected a whole number, got 'x'"),
        (["--level", "5"], r"option level=5: the image has 3 level\(s\), 0 to 2"),
        (["--time", "1"], "option time=1: the image has no time axis"),
    ],
)
def test_a_bad_value_is_exit_2_with_one_message(volvis, ome_zarr, argv, problem):
    outcome = volvis("info", ome_zarr, *argv)
    assert outcome.code == 2
    assert outcome.err.startswith("volvis: error: ")
    assert len(outcome.err.splitlines()) == 1
    assert re.search(problem, outcome.err), outcome.err


def test_a_bad_budget_in_the_environment_is_exit_2_with_one_message(volvis, ome_zarr, monkeypatch):
    monkeypatch.setenv(MEMORY_BUDGET_ENV, "lots")
    outcome = volvis("info", ome_zarr)
    assert outcome.code == 2
    assert outcome.err.count("\n") == 1
    assert f"{MEMORY_BUDGET_ENV}: 'lots' is not a size" in outcome.err


def test_a_render_keeps_the_level_and_renders_again_identically(volvis, ome_zarr, tmp_path):
    image, again = tmp_path / "blob.png", tmp_path / "again.png"
    budget = str(LEVEL_BYTES[1])
    rendered = volvis("render", ome_zarr, "--memory-budget", budget, "--size", SIZE, "-o", image)
    assert rendered.code == 0, rendered.err
    scene = json.loads(volvis("scene", image).out)
    assert scene["volume"]["options"] == {"level": "auto", "overview": 2}
    assert "in bricks" in rendered.out
    outcome = volvis("rerender", image, "-o", again)  # the default budget would open level 0
    assert outcome.code == 0, outcome.err
    assert "identical" in outcome.out


def test_a_level_beyond_the_budget_renders_from_its_bricks_like_the_level_read_whole(
    volvis, ome_zarr, tmp_path
):
    whole, bricks = tmp_path / "whole.png", tmp_path / "bricks.png"
    common = ["--level", "0", "--size", SIZE, "--mode", "mip"]
    assert volvis("render", ome_zarr, *common, "-o", whole).code == 0
    outcome = volvis("render", ome_zarr, *common, "--memory-budget", "100", "-o", bricks)
    assert outcome.code == 0, outcome.err
    assert "OME-Zarr level 0 of 3 (22×18×14) in bricks" in outcome.out
    from PIL import Image

    first, second = (np.asarray(Image.open(p)).astype(int) for p in (whole, bricks))
    assert np.abs(first - second).max() <= 1


def test_a_broken_chunk_met_in_a_frame_is_one_clear_error(volvis, ome_zarr, tmp_path):
    chunk = next(path for path in sorted((ome_zarr / "0").rglob("*")) if path.is_file()
                 and path.name != "zarr.json")  # fmt: skip
    chunk.write_bytes(b"not a chunk")
    outcome = volvis("render", ome_zarr, "--level", "0", "--memory-budget", "100", "--size",
                     SIZE, "-o", tmp_path / "x.png")  # fmt: skip
    assert outcome.code == 2
    assert outcome.err.startswith("volvis: error: ") and len(outcome.err.splitlines()) == 1
    assert "blob.ome.zarr" in outcome.err
