"""Every reader, every kind of bad input: one VolumeReadError naming the file and the problem."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from volvis.io import VolumeReadError, read_volume
from volvis.model.memory import MEMORY_HEADROOM_MIN_BYTES


def _fld(tmp, files, data):
    path = files.fld(tmp / "v.fld", data)
    return path, path


def _nrrd(tmp, files, data):
    path = files.nrrd(tmp / "v.nrrd", data)
    return path, path


def _mhd(tmp, files, data):
    path = files.mhd(tmp / "v.mhd", data)
    return path, tmp / "v.raw"


def _nifti(tmp, files, data):
    path = files.nifti(tmp / "v.nii", data)
    return path, path


def _dicom(tmp, files, data):
    paths = files.dicom(tmp / "series", data.astype("u2"), intercept=0.0)
    return tmp / "series", paths[-1]


def _tiff(tmp, files, data):
    path = files.tiff(tmp / "v.tif", data)
    return path, path


def _npy(tmp, files, data):
    path = files.npy(tmp / "v.npy", data)
    return path, path


def _raw(tmp, files, data):
    path = files.raw(tmp, data)
    return path, path


def _tuwien(tmp, files, data):
    path = files.tuwien(tmp / "v.dat", data.astype("u2"))
    return path, path


#: format -> (writer, whether it can hold float data, suffix for a stray file)
WRITERS = {
    "fld": (_fld, True, ".fld"),
    "nrrd": (_nrrd, True, ".nrrd"),
    "metaimage": (_mhd, True, ".mha"),
    "nifti": (_nifti, True, ".nii"),
    "dicom": (_dicom, False, ".dcm"),
    "tiff": (_tiff, True, ".tif"),
    "numpy": (_npy, True, ".npy"),
    "raw": (_raw, True, "_5x3x4_uint8.raw"),
    "tuwien": (_tuwien, False, ".dat"),
}
FORMATS = list(WRITERS)
FLOAT_FORMATS = [f for f, (_, holds_float, _) in WRITERS.items() if holds_float]


def _ramp(files) -> np.ndarray:
    return files.ramp((6, 16, 16), "u1")


def _refused(path: Path, pattern: str | None = None) -> VolumeReadError:
    with pytest.raises(VolumeReadError, match=pattern) as caught:
        read_volume(path)
    error = caught.value
    assert str(error) == f"{error.path}: {error.problem}"
    assert f"{error.path}: " not in error.problem  # not wrapped twice
    return error


@pytest.mark.parametrize("fmt", FORMATS)
def test_valid_file_reads(tmp_path, files, fmt):
    data = _ramp(files)
    path, _ = WRITERS[fmt][0](tmp_path, files, data)
    np.testing.assert_array_equal(read_volume(path).data, data)


@pytest.mark.parametrize("fmt", FORMATS)
def test_truncated_data(tmp_path, files, fmt):
    path, data_file = WRITERS[fmt][0](tmp_path, files, _ramp(files))
    data_file.write_bytes(data_file.read_bytes()[: int(data_file.stat().st_size * 0.7)])
    error = _refused(path)
    assert Path(error.path).name in (path.name, data_file.name)


@pytest.mark.parametrize("fmt", FORMATS)
def test_garbage_file(tmp_path, files, fmt):
    suffix = WRITERS[fmt][2]
    folder = tmp_path / "junk"
    folder.mkdir()
    path = folder / f"garbage{suffix}"
    path.write_bytes(np.random.default_rng(7).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    _refused(folder if fmt == "dicom" else path)


@pytest.mark.parametrize("fmt", FORMATS)
def test_empty_file(tmp_path, files, fmt):
    path = tmp_path / f"empty{WRITERS[fmt][2]}"
    path.write_bytes(b"")
    _refused(path, "empty")


@pytest.mark.parametrize("fmt", FORMATS)
def test_constant_volume(tmp_path, files, fmt):
    path, _ = WRITERS[fmt][0](tmp_path, files, np.full((6, 16, 16), 7, np.uint8))
    _refused(path, r"every voxel has the same value \(7\)")


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("fmt", FLOAT_FORMATS)
def test_nan_or_infinite_values(tmp_path, files, fmt, bad):
    data = _ramp(files).astype(np.float32)
    data[3, 4, 5] = bad
    path, _ = WRITERS[fmt][0](tmp_path, files, data)
    _refused(path, "NaN or infinite")


@pytest.mark.parametrize("fmt", FORMATS)
def test_memory_is_checked_before_the_voxels_are_read(tmp_path, files, fmt, monkeypatch):
    path, _ = WRITERS[fmt][0](tmp_path, files, _ramp(files))
    available = MEMORY_HEADROOM_MIN_BYTES + 1000  # leaves 1000 bytes for the volume
    monkeypatch.setattr("volvis.model.memory.available_memory_bytes", lambda: available)
    _refused(path, "more than the 1000 B of memory free for it now")


def test_nifti_header_dims_beyond_memory(tmp_path, files):
    path, _ = _nifti(tmp_path, files, _ramp(files))
    header = bytearray(path.read_bytes())
    header[42:48] = np.array([32000, 32000, 32000], "<i2").tobytes()  # dim[1..3]
    path.write_bytes(bytes(header))
    _refused(path, "of memory free for it now")
