"""NumPy reader: .npy (memory-mapped), .npz with one array, no unpickling, type conversions."""

from __future__ import annotations

import io
import zipfile

import numpy as np
import pytest

from volvis.io import VolumeReadError, read_volume


def test_npy_is_zyx_and_memory_mapped(tmp_path, files):
    data = files.ramp((4, 3, 5), "i2")
    volume = read_volume(files.npy(tmp_path / "v.npy", data), spacing=(1, 2, 3))
    np.testing.assert_array_equal(volume.data, data)
    assert volume.shape_xyz == (5, 3, 4)
    assert volume.spacing == (1.0, 2.0, 3.0)
    assert isinstance(volume.data.base, np.memmap) or isinstance(volume.data, np.memmap)
    assert volume.metadata["format"] == "NumPy"


def test_npz_with_one_array(tmp_path, files):
    data = files.ramp((4, 3, 5), "f4")
    np.savez_compressed(tmp_path / "one.npz", data)
    volume = read_volume(tmp_path / "one.npz")
    np.testing.assert_array_equal(volume.data, data)
    assert volume.metadata["array"] == "arr_0"


def test_npz_with_several_arrays_needs_a_name(tmp_path, files):
    np.savez(tmp_path / "two.npz", ct=files.ramp(), mask=files.ramp()[::-1])
    with pytest.raises(
        VolumeReadError, match=r"holds 2 arrays \(ct, mask\); pick one with array=NAME"
    ):
        read_volume(tmp_path / "two.npz")
    np.testing.assert_array_equal(
        read_volume(tmp_path / "two.npz", array="mask").data, files.ramp()[::-1]
    )
    with pytest.raises(VolumeReadError, match="no array 'bone'"):
        read_volume(tmp_path / "two.npz", array="bone")


def test_object_arrays_are_never_unpickled(tmp_path):
    np.save(tmp_path / "obj.npy", np.array([{"a": 1}, None], dtype=object), allow_pickle=True)
    with pytest.raises(VolumeReadError, match="Python objects"):
        read_volume(tmp_path / "obj.npy")


@pytest.mark.parametrize(
    ("dtype", "stored"),
    [("bool", "uint8"), ("float16", "float32"), ("int64", "int32"), (">u2", "uint16")],
)
def test_unsupported_types_are_converted(tmp_path, files, dtype, stored):
    data = (files.ramp() % 2).astype(dtype) if dtype == "bool" else files.ramp().astype(dtype)
    volume = read_volume(files.npy(tmp_path / "c.npy", data))
    assert volume.data.dtype == np.dtype(stored)
    np.testing.assert_array_equal(volume.data, data)


def test_two_d_and_padded_four_d_arrays(tmp_path, files):
    assert read_volume(files.npy(tmp_path / "a.npy", files.ramp()[0])).shape_xyz == (5, 3, 1)
    assert read_volume(files.npy(tmp_path / "b.npy", files.ramp()[None])).shape_xyz == (5, 3, 4)
    with pytest.raises(VolumeReadError, match="4-D"):
        read_volume(files.npy(tmp_path / "c.npy", np.stack([files.ramp()] * 2)))


def test_complex_data_is_refused(tmp_path, files):
    with pytest.raises(VolumeReadError, match="not a real scalar type"):
        read_volume(files.npy(tmp_path / "z.npy", files.ramp().astype(np.complex64)))


def test_truncated_npy(tmp_path, files):
    path = files.npy(tmp_path / "t.npy", files.ramp((4, 3, 5), "i2"))
    path.write_bytes(path.read_bytes()[:-10])
    with pytest.raises(VolumeReadError, match="truncated: 4×3×5 int16 needs 120 bytes"):
        read_volume(path)


def test_truncated_npz(tmp_path, files):
    np.savez_compressed(tmp_path / "t.npz", files.ramp((8, 8, 8), "f4"))
    path = tmp_path / "t.npz"
    path.write_bytes(path.read_bytes()[:-60])
    with pytest.raises(VolumeReadError, match=r"cannot read the \.npz archive"):
        read_volume(path)


def test_huge_shape_in_the_header_is_refused_before_reading(tmp_path):
    path = tmp_path / "huge.npy"
    header = b"{'descr': '<f8', 'fortran_order': False, 'shape': (100000, 100000, 100000), }"
    header += b" " * (117 - len(header)) + b"\n"
    path.write_bytes(b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header + bytes(64))
    with pytest.raises(VolumeReadError, match="of memory free for it now"):
        read_volume(path)


@pytest.mark.parametrize("save", [np.savez, np.savez_compressed])
def test_npz_member_in_fortran_order(tmp_path, files, save):
    data = np.asfortranarray(files.ramp((4, 3, 5), "u2"))
    save(tmp_path / "f.npz", ct=data)
    np.testing.assert_array_equal(read_volume(tmp_path / "f.npz").data, data)


def test_npz_member_whose_header_disagrees_with_its_size(tmp_path, files):
    payload = io.BytesIO()
    np.save(payload, files.ramp((4, 3, 5), "u1"))
    with zipfile.ZipFile(tmp_path / "short.npz", "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("arr_0.npy", payload.getvalue()[:-7])
    with pytest.raises(
        VolumeReadError, match=r"truncated: the array 'arr_0.npy' \(4×3×5 uint8\) needs 60 bytes"
    ):
        read_volume(tmp_path / "short.npz")


def test_npy_header_longer_than_the_limit_is_refused(tmp_path):
    path = tmp_path / "long.npy"
    header = b"{'descr': '<u1', 'fortran_order': False, 'shape': (2,), }" + b" " * 70000 + b"\n"
    path.write_bytes(
        b"\x93NUMPY\x02\x00" + len(header).to_bytes(4, "little") + header + b"\x01\x02"
    )
    with pytest.raises(VolumeReadError, match=r"bad \.npy header: EOF"):
        read_volume(path)
