"""The entry point: format detection, options, progress, errors, supported formats."""

from __future__ import annotations

import pickle
import subprocess
import sys

import numpy as np
import pytest

import volvis
from volvis.io import VolumeReadError, read_volume, supported_formats


def test_error_is_a_value_error_carrying_path_and_problem():
    error = VolumeReadError("/data/x.fld", "the file is empty")
    assert isinstance(error, ValueError)
    assert (error.path, error.problem) == ("/data/x.fld", "the file is empty")
    assert str(error) == "/data/x.fld: the file is empty"
    copy = pickle.loads(pickle.dumps(error))
    assert (copy.path, copy.problem) == (error.path, error.problem)


def test_supported_formats_describe_every_reader():
    formats = supported_formats()
    names = [f.name for f in formats]
    assert names == [
        "AVS field", "NRRD", "MetaImage", "NIfTI", "OME-Zarr", "DICOM series", "TIFF stack",
        "NumPy", "raw", "TU Wien dat",
    ]  # fmt: skip
    for name, suffixes, description in formats:
        assert suffixes and all(s.startswith(".") and s == s.lower() for s in suffixes)
        assert description and name


def test_magic_wins_over_a_wrong_suffix(tmp_path, files):
    data = files.ramp()
    path = files.nrrd(tmp_path / "really_nrrd.fld", data)
    volume = read_volume(path)
    assert volume.metadata["format"] == "NRRD"
    npy = files.npy(tmp_path / "array.npy", data).rename(tmp_path / "array_5x3x4_uint8.raw")
    assert read_volume(npy).metadata["format"] == "NumPy"


def test_gzip_nifti_is_recognised_by_its_magic(tmp_path, files):
    path = files.nifti(tmp_path / "brain.nii.gz", files.ramp()).rename(tmp_path / "brain.bin")
    assert read_volume(path).metadata["format"] == "NIfTI"


def test_format_can_be_forced_by_key_name_or_suffix(tmp_path, files):
    path = files.mhd(tmp_path / "v.header", files.ramp())
    for name in ("metaimage", "MetaImage", "mhd", ".mha"):
        assert read_volume(path, format=name).metadata["format"] == "MetaImage"
    with pytest.raises(VolumeReadError, match="unknown format 'vtk'"):
        read_volume(path, format="vtk")


def test_unknown_file_type(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("hello")
    with pytest.raises(VolumeReadError, match="unknown file type"):
        read_volume(path)


def test_missing_path(tmp_path):
    with pytest.raises(VolumeReadError, match="no such file or folder") as caught:
        read_volume(tmp_path / "gone.nrrd")
    assert caught.value.path == str(tmp_path / "gone.nrrd")


def test_folder_without_known_files(tmp_path):
    (tmp_path / "a.txt").write_text("x")
    with pytest.raises(VolumeReadError, match="holds no files of a known kind"):
        read_volume(tmp_path)


def test_options_that_do_not_apply_are_refused(tmp_path, files):
    path = files.fld(tmp_path / "v.fld", files.ramp())
    with pytest.raises(VolumeReadError, match=r"option\(s\) shape do not apply to AVS field"):
        read_volume(path, shape=(1, 2, 3))


def test_volume_has_name_metadata_and_read_only_data(tmp_path, files):
    path = files.tuwien(tmp_path / "head.dat", files.ramp((4, 3, 5), "u2"))
    volume = volvis.read_volume(str(path))
    assert volume.name == "head.dat"
    assert volume.metadata["path"] == str(path)
    assert volume.metadata["format"] == "TU Wien dat"
    assert not volume.data.flags.writeable


def test_progress_rises_to_one_in_chunks(tmp_path, files, monkeypatch):
    monkeypatch.setattr("volvis.io.common.CHUNK_BYTES", 1000)
    data = files.ramp((10, 20, 30), "u2")
    seen = []
    read_volume(files.raw(tmp_path, data), progress=seen.append)
    assert len(seen) >= 12
    assert seen == sorted(seen) and seen[-1] == 1.0 and 0 < seen[0] < 1


def test_an_exception_from_progress_propagates_unchanged(tmp_path, files):
    class Cancelled(Exception):
        pass

    def cancel(fraction):
        raise Cancelled

    with pytest.raises(Cancelled):
        read_volume(files.raw(tmp_path, files.ramp()), progress=cancel)


def test_library_errors_are_wrapped(tmp_path, files, monkeypatch):
    import nrrd

    def broken(*args, **kwargs):
        raise KeyError("sizes")

    monkeypatch.setattr(nrrd, "read_header", broken)
    with pytest.raises(VolumeReadError, match="cannot read it: KeyError") as caught:
        read_volume(files.nrrd(tmp_path / "v.nrrd", files.ramp()))
    assert isinstance(caught.value.__cause__, KeyError)


def test_importing_io_loads_neither_the_builtin_volumes_nor_heavy_libraries():
    code = (
        "import sys, volvis.io; "
        "print(sorted(m for m in ('volvis.data', 'nibabel', 'pydicom', 'tifffile', 'nrrd')"
        " if m in sys.modules))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == "[]"


def test_dtype_conversion_keeps_values(tmp_path, files):
    data = (files.ramp().astype(np.int64) - 100) * 1000
    volume = read_volume(files.npy(tmp_path / "wide.npy", data))
    assert volume.data.dtype == np.int32
    np.testing.assert_array_equal(volume.data, data)
