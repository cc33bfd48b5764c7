"""What a user opens (volvis.io.sources): a file, the demo or a phantom, and its reference."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.io import VolumeReadError
from volvis.io.sources import open_source
from volvis.model.scene import VolumeReference


def test_a_file_is_read_with_its_options_and_referenced_as_given(tmp_path):
    path = tmp_path / "v.npy"
    np.save(path, np.arange(24, dtype=np.uint8).reshape(2, 3, 4))
    fractions: list[float] = []
    source = open_source(path, options={"format": "npy"}, progress=fractions.append)
    assert source.volume.shape_xyz == (4, 3, 2) and fractions[-1] == 1.0
    assert source.reference == VolumeReference(
        path=str(path), options={"format": "npy"}, sha256=source.volume.sha256
    )


def test_the_demo_and_a_phantom_are_built_with_their_parameters():
    demo = open_source(demo=True, options={"size": 64})
    assert demo.volume.shape_xyz == (64, 64, 64)
    assert demo.reference.demo and demo.reference.options == {"size": 64}
    sphere = open_source(phantom="sphere", options={"n": 12})
    assert sphere.reference.phantom == "sphere" and sphere.volume.shape_xyz == (12, 12, 12)


def test_errors_name_the_file_or_the_parameter(tmp_path):
    with pytest.raises(VolumeReadError, match="no such file"):
        open_source(tmp_path / "gone.npy")
    with pytest.raises(ValueError, match="no parameter no_such"):
        open_source(phantom="sphere", options={"no_such": 1})
