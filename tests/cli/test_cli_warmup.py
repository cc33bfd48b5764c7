"""``volvis warmup``: every kernel is compiled for the voxel type asked for, and the conversion
of frames to 8 bits."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.model import RenderSettings, Volume
from volvis.render import MODES, engine
from volvis.render.kernels.rgba8 import fill_rgba8


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_warmup_compiles_every_kernel_for_the_dtype(volvis, jobs):
    result = volvis("warmup", "--dtype", "int8", "--jobs", jobs)
    assert result.code == 0, result.err
    assert "rendered 7 warm-up frames" in result.out
    # one line per kernel, for the type whose kernels read int8 volumes
    for kernel in ("slicer", "mip", "minip", "average", "composite, tf2d", "isosurface"):
        assert f"{kernel} for int16:" in result.out, result.out
    volume = Volume(np.zeros((2, 2, 2), dtype=np.int8))
    for mode in MODES:
        assert engine.kernel_ready(volume, RenderSettings(mode=mode)), mode
    assert fill_rgba8.signatures, "the 8-bit conversion of frames is compiled too"


def test_warmup_refuses_an_unknown_dtype(volvis):
    result = volvis("warmup", "--dtype", "complex64")
    assert result.code == 2
    assert "complex64" in result.err


def test_warmup_refuses_no_jobs(volvis):
    result = volvis("warmup", "--jobs", "0")
    assert result.code == 2
    assert "--jobs" in result.err


def test_warmup_compiles_only_the_techniques_asked_for(volvis):
    result = volvis("warmup", "--mode", "tf2d", "--mode", "mip", "--jobs", "1")
    assert result.code == 0, result.err
    assert "composite, tf2d for uint8:" in result.out and "mip for uint8:" in result.out
    assert "isosurface" not in result.out and "slicer" not in result.out
