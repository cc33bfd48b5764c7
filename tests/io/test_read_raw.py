"""Headerless raw and TU Wien .dat readers."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.io import VolumeReadError, read_volume


def test_raw_with_explicit_options(tmp_path, files):
    data = files.ramp((4, 3, 5), "u2") * 100
    path = tmp_path / "scan.bin.raw"
    path.write_bytes(b"HEADER" + data.astype(">u2").tobytes())
    volume = read_volume(
        path, shape=(5, 3, 4), dtype="uint16", byte_order="big", offset=6, spacing="1,2,3"
    )
    np.testing.assert_array_equal(volume.data, data)
    assert volume.spacing == (1.0, 2.0, 3.0)
    assert volume.metadata["format"] == "raw"


def test_a_dtype_that_names_its_byte_order_is_read_in_it(tmp_path, files):
    data = files.ramp((4, 3, 5), "u2") * 100
    path = tmp_path / "scan.raw"
    path.write_bytes(data.astype(">u2").tobytes())
    np.testing.assert_array_equal(read_volume(path, shape=(5, 3, 4), dtype=">u2").data, data)
    swapped = read_volume(path, shape=(5, 3, 4), dtype=">u2", byte_order="little")
    np.testing.assert_array_equal(swapped.data, data.byteswap())  # byte_order wins


def test_raw_geometry_from_the_file_name(tmp_path, files):
    data = files.ramp((4, 3, 5), "f4")
    volume = read_volume(files.raw(tmp_path, data, "tooth"))
    assert volume.name == "tooth_5x3x4_float32.raw"
    np.testing.assert_array_equal(volume.data, data)


def test_raw_without_options_or_telling_name(tmp_path):
    (tmp_path / "plain.raw").write_bytes(bytes(range(60)))
    with pytest.raises(VolumeReadError, match="needs the options shape"):
        read_volume(tmp_path / "plain.raw")


def test_any_file_can_be_read_as_raw(tmp_path):
    (tmp_path / "volume.img").write_bytes(bytes(range(24)))
    volume = read_volume(tmp_path / "volume.img", format="raw", shape="4x3x2", dtype="u1")
    assert volume.shape_xyz == (4, 3, 2)


@pytest.mark.parametrize(
    ("options", "problem"),
    [
        ({"shape": (5, 3, 5)}, "truncated: 5×3×5 uint8 needs 75 bytes"),
        ({"shape": (5, 3, 3)}, "size mismatch"),
        ({"dtype": "complex64"}, "not an integer or float type"),
        ({"dtype": "voxel"}, "not a NumPy type name"),
        ({"shape": (5, 3)}, "three positive numbers"),
        ({"byte_order": "middle"}, "byte_order='middle'"),
        ({"offset": -2}, "must not be negative"),
        ({"shape": (100000, 100000, 100000)}, "of memory free for it now"),
    ],
)
def test_bad_raw_options(tmp_path, files, options, problem):
    path = files.raw(tmp_path, files.ramp((4, 3, 5)))
    with pytest.raises(VolumeReadError, match=problem):
        read_volume(path, **options)


def test_tuwien_dat(tmp_path, files):
    data = files.ramp((4, 3, 5), "u2") * 16
    volume = read_volume(files.tuwien(tmp_path / "head.dat", data))
    np.testing.assert_array_equal(volume.data, data)
    assert volume.data.dtype == np.uint16
    assert volume.metadata["format"] == "TU Wien dat"


@pytest.mark.parametrize(("cut", "left"), [(1, "119"), (118, "2"), (120, "0")])
def test_tuwien_truncated(tmp_path, files, cut, left):
    path = files.tuwien(tmp_path / "t.dat", files.ramp((4, 3, 5), "u2"))
    path.write_bytes(path.read_bytes()[:-cut])
    with pytest.raises(VolumeReadError, match=rf"\(5×3×4\) need 120 bytes .*, but {left} follow"):
        read_volume(path)


def test_tuwien_header_that_does_not_fit_the_file(tmp_path):
    (tmp_path / "text.dat").write_text("just some text that happens to be named .dat\n")
    with pytest.raises(VolumeReadError, match=r"truncated or not a TU Wien \.dat volume"):
        read_volume(tmp_path / "text.dat")


def test_tuwien_header_too_short(tmp_path):
    (tmp_path / "short.dat").write_bytes(b"\x01\x00\x02")
    with pytest.raises(VolumeReadError, match="6-byte header is incomplete"):
        read_volume(tmp_path / "short.dat")


def test_tuwien_dims_beyond_physical_memory(tmp_path):
    path = tmp_path / "huge.dat"
    dims = (30000, 30000, 5000)  # 9 TB of voxels: a sparse file of the right size
    with open(path, "wb") as stream:
        stream.write(np.array(dims, "<u2").tobytes())
        try:
            stream.truncate(6 + 2 * int(np.prod(dims, dtype=np.int64)))
        except OSError:
            pytest.skip("this file system cannot hold a sparse 9 TB file")
    with pytest.raises(VolumeReadError, match="of memory free for it now"):
        read_volume(path)
