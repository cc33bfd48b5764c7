"""A volume from a dask array: its pyramid made lazily, a level held, frames of finer levels
read in bricks equal to the array rendered whole."""

from __future__ import annotations

import numpy as np
import pytest
from tests.render.helpers import TURNED, blob_volume, settings_for

from volvis.analysis.downsample import halve
from volvis.io import volume_from_dask
from volvis.model import RenderMode
from volvis.model.memory import MEMORY_BUDGET_BYTES
from volvis.render import render

da = pytest.importorskip("dask.array")


@pytest.fixture
def whole():
    return blob_volume("uint8", shape_zyx=(30, 34, 38), spacing=(0.5, 1.0, 2.0))


@pytest.fixture(autouse=True)
def two_levels(monkeypatch):
    monkeypatch.setattr("volvis.io.dask_volume.TOP_VOXELS", 20)  # (30, 34, 38) then one more


@pytest.fixture
def budget():
    tokens = []
    yield lambda size: tokens.append(MEMORY_BUDGET_BYTES.set(size))
    for token in reversed(tokens):
        MEMORY_BUDGET_BYTES.reset(token)


def test_levels_are_the_array_halved(whole):
    from volvis.io.dask_volume import halved_levels

    levels = halved_levels(da.from_array(whole.data, chunks=10))
    assert [level.shape for level in levels] == [(30, 34, 38), (15, 17, 19)]
    assert np.array_equal(levels[1].compute(), halve(whole.data))


def test_an_array_that_fits_is_held_whole(whole, budget):
    budget(10**9)
    volume = volume_from_dask(da.from_array(whole.data, chunks=16), whole.spacing, name="sim")
    assert volume.pyramid_level == 0 and np.array_equal(volume.data, whole.data)
    assert volume.spacing == whole.spacing and volume.name == "sim"
    assert volume.pyramid.value_range == whole.value_range


def test_an_array_beyond_the_budget_is_read_in_bricks(whole, budget):
    budget(1000)
    volume = volume_from_dask(da.from_array(whole.data, chunks=16), whole.spacing,
                              level_policy=0)  # fmt: skip
    assert volume.pyramid_level == 1 and volume.shape_xyz == (19, 17, 15)
    for mode in (RenderMode.MIP, RenderMode.COMPOSITE):
        settings = settings_for(whole, (40, 32), mode=mode, camera=TURNED)
        result = render(volume, settings)
        assert result.bricks is not None and result.bricks.level == 0
        assert np.abs(result.image - render(whole, settings).image).max() <= 1 / 255


@pytest.mark.parametrize(
    ("array", "levels", "problem"),
    [
        (np.zeros((4, 4)), None, "a 3-D array"),
        (np.zeros((4, 4, 4), np.complex64), None, "supported type"),
        (np.zeros((8, 8, 8), np.uint8), [np.zeros((3, 4, 4), np.uint8)], "not \\(4, 4, 4\\)"),
    ],
)
def test_bad_arrays_are_one_clear_error(array, levels, problem):
    lazy = None if levels is None else [da.from_array(level) for level in levels]
    with pytest.raises(ValueError, match=problem):
        volume_from_dask(da.from_array(array), levels=lazy)
