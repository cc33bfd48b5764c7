"""``volvis warmup``: every kernel is compiled for the voxel type asked for, and the conversion
of frames to 8 bits."""

from __future__ import annotations

import numpy as np

from volvis.model import RenderSettings, Volume
from volvis.render import MODES, engine


def test_warmup_compiles_every_kernel_for_the_dtype(volvis):
    result = volvis("warmup", "--dtype", "int8")
    assert result.code == 0, result.err
    assert "rendered 7 warm-up frames" in result.out
    volume = Volume(np.zeros((2, 2, 2), dtype=np.int8))
    for mode in MODES:
        assert engine.kernel_ready(volume, RenderSettings(mode=mode)), mode
    assert engine._rgba8.signatures, "the 8-bit conversion of frames is compiled too"


def test_warmup_refuses_an_unknown_dtype(volvis):
    result = volvis("warmup", "--dtype", "complex64")
    assert result.code == 2
    assert "complex64" in result.err
