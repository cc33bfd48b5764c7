"""The volume a scene names: found as given or beside the scene, or a clear error."""

from __future__ import annotations

import os

import numpy as np
import pytest

from volvis.io import VolumeReadError
from volvis.io.references import open_reference
from volvis.model.scene import VolumeReference


def ramp() -> np.ndarray:
    """A small volume whose voxels all differ."""
    return np.arange(60, dtype=np.uint8).reshape(4, 3, 5)


def test_a_relative_path_is_found_beside_the_scene(tmp_path, monkeypatch):
    folder = tmp_path / "project"
    folder.mkdir()
    np.save(folder / "v.npy", ramp())
    monkeypatch.chdir(tmp_path)
    reference = VolumeReference(path="v.npy", sha256="0" * 64)
    fractions: list[float] = []
    volume = open_reference(reference, folder / "scene.json", progress=fractions.append)
    np.testing.assert_array_equal(volume.data, ramp())
    assert fractions and fractions[-1] == 1.0


def test_the_path_as_given_wins_over_the_one_beside_the_scene(tmp_path, monkeypatch):
    (tmp_path / "project").mkdir()
    np.save(tmp_path / "v.npy", ramp())
    np.save(tmp_path / "project" / "v.npy", ramp()[::-1].copy())
    monkeypatch.chdir(tmp_path)
    reference = VolumeReference(path="v.npy", sha256="0" * 64)
    volume = open_reference(reference, tmp_path / "project" / "scene.json")
    np.testing.assert_array_equal(volume.data, ramp())


def test_a_missing_volume_names_the_scene_the_path_and_the_digest(tmp_path):
    reference = VolumeReference(path="gone.npy", sha256="ab" * 32)
    with pytest.raises(VolumeReadError) as caught:
        open_reference(reference, tmp_path / "scene.json")
    message = str(caught.value)
    assert message.startswith(str(tmp_path / "scene.json"))
    assert f"needs the volume gone.npy (sha256 {'ab' * 32})" in message
    assert f"looked for in {os.getcwd()} and in {tmp_path})" in message
    assert message.count("gone.npy") == 1


def test_a_missing_volume_at_an_absolute_path_is_named_once(tmp_path):
    reference = VolumeReference(path=str(tmp_path / "gone.npy"), sha256="ab" * 32)
    with pytest.raises(VolumeReadError) as caught:
        open_reference(reference, tmp_path / "scene.json")
    assert str(caught.value).count("gone.npy") == 1


def test_a_phantom_with_a_bad_parameter_is_a_read_error(tmp_path):
    reference = VolumeReference(phantom="sphere", options={"no_such": 1}, sha256="0" * 64)
    with pytest.raises(VolumeReadError, match="phantom 'sphere'"):
        open_reference(reference, tmp_path / "scene.json")


def test_a_phantom_is_built_with_its_options(tmp_path):
    reference = VolumeReference(phantom="sphere", options={"n": 12}, sha256="0" * 64)
    volume = open_reference(reference, tmp_path / "scene.json")
    assert volume.shape_xyz == (12, 12, 12)
