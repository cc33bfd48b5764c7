"""MetaImage reader: .mhd + .raw, .mha LOCAL, header size, byte order, zlib, the channel fix-up."""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from volvis.io import VolumeReadError, VolumeReadWarning, read_volume


def test_mhd_with_raw_spacing_and_offset(tmp_path, files):
    data = files.ramp((4, 3, 5), "i2") - 30
    path = files.mhd(
        tmp_path / "v.mhd", data, fields="ElementSpacing = 0.5 1 2.5\nOffset = 1 2 3\n"
    )
    volume = read_volume(path)
    np.testing.assert_array_equal(volume.data, data)
    assert volume.spacing == (0.5, 1.0, 2.5)
    assert volume.origin == (1.0, 2.0, 3.0)
    assert volume.metadata["format"] == "MetaImage"


def test_mha_with_local_data_and_big_endian(tmp_path, files):
    data = files.ramp((4, 3, 5), "u2") * 300
    header = "NDims = 3\nDimSize = 5 3 4\nElementType = MET_USHORT\nElementByteOrderMSB = True\n"
    path = tmp_path / "v.mha"
    path.write_bytes((header + "ElementDataFile = LOCAL\n").encode() + data.astype(">u2").tobytes())
    np.testing.assert_array_equal(read_volume(path).data, data)


@pytest.mark.parametrize(("header_size", "prefix"), [("16", b"x" * 16), ("-1", b"junk" * 5)])
def test_header_size_skips_bytes_in_the_data_file(tmp_path, files, header_size, prefix):
    data = files.ramp((4, 3, 5))
    path = files.mhd(tmp_path / "h.mhd", data, fields=f"HeaderSize = {header_size}\n")
    raw = tmp_path / "h.raw"
    raw.write_bytes(prefix + raw.read_bytes())
    np.testing.assert_array_equal(read_volume(path).data, data)


def test_compressed_data(tmp_path, files):
    data = files.ramp((6, 5, 4), "f4")
    path = files.mhd(tmp_path / "z.mhd", data, fields="CompressedData = True\n")
    raw = tmp_path / "z.raw"
    raw.write_bytes(zlib.compress(raw.read_bytes()))
    np.testing.assert_array_equal(read_volume(path).data, data)


def test_two_dimensional_image_is_one_slice(tmp_path):
    path = tmp_path / "s.mha"
    header = "NDims = 2\nDimSize = 4 3\nElementType = MET_UCHAR\nElementSpacing = 2 3\n"
    path.write_bytes((header + "ElementDataFile = LOCAL\n").encode() + bytes(range(12)))
    volume = read_volume(path)
    assert volume.shape_xyz == (4, 3, 1)
    assert volume.spacing == (2.0, 3.0, 1.0)


def test_claimed_channels_that_the_file_cannot_hold_are_read_as_one_with_a_warning(tmp_path, files):
    data = files.ramp((4, 3, 5))
    path = files.mhd(
        tmp_path / "t.mhd", data, fields="ElementNumberOfChannels = 4\nHeaderSize = -1\n"
    )
    with pytest.warns(VolumeReadWarning, match="ElementNumberOfChannels = 4.*one channel"):
        volume = read_volume(path)
    np.testing.assert_array_equal(volume.data, data)


def test_real_multi_channel_data_is_refused(tmp_path, files):
    data = files.ramp((4, 3, 5 * 3))
    path = files.mhd(tmp_path / "c.mhd", data, fields="ElementNumberOfChannels = 3\n")
    path.write_text(path.read_text().replace("DimSize = 15 3 4", "DimSize = 5 3 4"))
    with pytest.raises(VolumeReadError, match="only scalar"):
        read_volume(path)


@pytest.mark.parametrize(
    ("change", "problem"),
    [
        (("MET_UCHAR", "MET_COMPLEX"), "unknown ElementType 'MET_COMPLEX'"),
        (("DimSize = 5 3 4", "DimSize = 5 3 9"), "truncated: 5×3×9 uint8 needs 135 bytes"),
        (("DimSize = 5 3 4", "DimSize = 5 3 2"), "size mismatch"),
        (("DimSize = 5 3 4", "DimSize = 5 3"), "needs 3 numbers"),
        (("h.raw", "missing.raw"), "ElementDataFile 'missing.raw' does not exist"),
        (("NDims = 3", "NDims = 4\nXX"), "a header line is not Key = Value"),
        (("DimSize = 5 3 4", "DimSize = 50000 50000 50000"), "of memory free for it now"),
        (("ElementDataFile = h.raw", "ElementDataFile = slice%03d.raw 1 4 1"), "not supported"),
    ],
)
def test_bad_headers(tmp_path, files, change, problem):
    path = files.mhd(tmp_path / "h.mhd", files.ramp((4, 3, 5)))
    path.write_text(path.read_text().replace(*change))
    with pytest.raises(VolumeReadError, match=problem):
        read_volume(path)


def test_header_without_element_data_file(tmp_path):
    path = tmp_path / "n.mhd"
    path.write_text("NDims = 3\nDimSize = 2 2 2\nElementType = MET_UCHAR\n")
    with pytest.raises(VolumeReadError, match="no ElementDataFile"):
        read_volume(path)


def test_corrupt_compressed_data(tmp_path, files):
    path = files.mhd(tmp_path / "z.mhd", files.ramp(), fields="CompressedData = True\n")
    (tmp_path / "z.raw").write_bytes(b"certainly not zlib")
    with pytest.raises(VolumeReadError, match="zlib data is corrupt"):
        read_volume(path)
