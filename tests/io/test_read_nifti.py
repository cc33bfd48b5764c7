"""NIfTI reader: axis order, zooms, scaling only when not identity, 4-D series, bad files."""

from __future__ import annotations

import gzip

import numpy as np
import pytest

from volvis.io import VolumeReadError, VolumeReadWarning, read_volume


@pytest.mark.parametrize("name", ["v.nii", "v.nii.gz"])
def test_axis_order_zooms_and_integer_type_are_kept(tmp_path, files, name):
    data = files.ramp((4, 3, 5), "i2") - 20
    volume = read_volume(files.nifti(tmp_path / name, data, zooms=(0.5, 1.5, 3.0)))
    assert volume.shape_xyz == (5, 3, 4)
    assert volume.data.dtype == np.int16
    np.testing.assert_array_equal(volume.data, data)
    assert volume.spacing == (0.5, 1.5, 3.0)
    assert volume.metadata["format"] == "NIfTI"


def test_whole_number_scaling_stays_int16(tmp_path, files):
    data = files.ramp((4, 3, 5), "i2")
    volume = read_volume(files.nifti(tmp_path / "s.nii", data, slope=2.0, inter=-100.0))
    assert volume.data.dtype == np.int16
    np.testing.assert_array_equal(volume.data, data * 2 - 100)


def test_fractional_scaling_gives_float32(tmp_path, files):
    data = files.ramp((4, 3, 5), "i2")
    volume = read_volume(files.nifti(tmp_path / "f.nii", data, slope=0.5, inter=1.0))
    assert volume.data.dtype == np.float32
    np.testing.assert_allclose(volume.data, data * 0.5 + 1.0)


def test_four_d_with_one_volume_is_squeezed(tmp_path, files):
    data = files.ramp((4, 3, 5), "u1")
    path = files.nifti(tmp_path / "one.nii", data[np.newaxis])
    np.testing.assert_array_equal(read_volume(path).data, data)


def test_four_d_series_needs_an_index(tmp_path, files):
    series = np.stack([files.ramp((4, 3, 5), "u1"), files.ramp((4, 3, 5), "u1")[::-1]])
    path = files.nifti(tmp_path / "series.nii", series)
    with pytest.raises(VolumeReadError, match=r"holds 2 volumes.*index=0\.\.1"):
        read_volume(path)
    np.testing.assert_array_equal(read_volume(path, index=1).data, series[1])
    with pytest.raises(VolumeReadError, match="index=2 is out of range"):
        read_volume(path, index=2)


def test_truncated_file(tmp_path, files):
    path = files.nifti(tmp_path / "t.nii", files.ramp((8, 8, 8), "f4"))
    path.write_bytes(path.read_bytes()[:-100])
    with pytest.raises(VolumeReadError, match="truncated"):
        read_volume(path)


def test_truncated_gzip_file(tmp_path, files):
    path = files.nifti(tmp_path / "t.nii.gz", files.ramp((16, 16, 16), "f4") * 1.5)
    path.write_bytes(path.read_bytes()[:-200])
    with pytest.raises(
        VolumeReadError, match=r"truncated: the header declares 16,736 bytes .* gzip"
    ):
        read_volume(path)


def test_wrong_magic_is_refused(tmp_path, files):
    path = files.nifti(tmp_path / "m.nii", files.ramp())
    raw = bytearray(path.read_bytes())
    raw[344:348] = b"xxxx"
    path.write_bytes(bytes(raw))
    with pytest.raises(VolumeReadError, match="not a NIfTI image"):
        read_volume(path)


@pytest.mark.parametrize(("units", "shown"), [("mm", "mm"), ("micron", "µm"), ("unknown", None)])
def test_the_spatial_unit_is_recorded_when_the_header_declares_one(tmp_path, files, units, shown):
    volume = read_volume(files.nifti(tmp_path / "u.nii", files.ramp(), units=units))
    assert volume.metadata.get("spacing_unit") == shown
    assert volume.length_unit == (shown or "units")


def test_the_affine_gives_the_patient_axes_turned_from_ras_to_lps(tmp_path, files):
    import nibabel

    # x along +A, y along +S, z along −R (= +L), in NIfTI's RAS world.
    affine = np.array([[0, 0, -2.0, 5], [1.5, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 0, 1]])
    data = files.ramp((4, 3, 5), "i2")
    image = nibabel.Nifti1Image(np.ascontiguousarray(data.T), affine)
    nibabel.save(image, str(tmp_path / "oriented.nii"))
    volume = read_volume(tmp_path / "oriented.nii")
    np.testing.assert_allclose(volume.patient_axes, [[0, -1, 0], [0, 0, 1], [1, 0, 0]], atol=1e-12)
    image.set_sform(None, code=0)
    image.set_qform(None, code=0)
    nibabel.save(image, str(tmp_path / "unknown.nii"))
    assert read_volume(tmp_path / "unknown.nii").patient_axes is None


def test_a_gzip_series_is_inflated_only_up_to_the_volume_picked(tmp_path, files):
    series = np.stack([files.ramp((4, 3, 5), "u1") + k for k in range(3)])
    path = files.nifti(tmp_path / "series.nii.gz", series)
    np.testing.assert_array_equal(read_volume(path, index=2).data, series[2])
    path.write_bytes(path.read_bytes() + gzip.compress(bytes(1000)))  # data after the image
    np.testing.assert_array_equal(read_volume(path, index=1).data, series[1])
    with pytest.raises(VolumeReadError, match="inflates to more than the 532 bytes"):
        read_volume(path, index=2)


def test_a_gzip_file_under_another_name_and_a_plain_file_named_nii_gz(tmp_path, files):
    data = files.ramp((4, 3, 5), "i2")
    gzipped = files.nifti(tmp_path / "v.nii.gz", data).rename(tmp_path / "v.nii")
    np.testing.assert_array_equal(read_volume(gzipped).data, data)
    plain = files.nifti(tmp_path / "p.nii", data).rename(tmp_path / "p.nii.gz")
    np.testing.assert_array_equal(read_volume(plain).data, data)


@pytest.mark.parametrize("name", ["v.nii", "v.nii.gz"])
def test_header_repairs_nibabel_logs_are_warnings_not_printed(tmp_path, files, capfd, name):
    path = files.nifti(tmp_path / "v.nii", files.ramp())
    raw = bytearray(path.read_bytes())
    raw[0:4] = np.array([0], "<i4").tobytes()  # sizeof_hdr must be 348
    target = tmp_path / name
    target.write_bytes(gzip.compress(bytes(raw)) if name.endswith(".gz") else bytes(raw))
    with pytest.warns(VolumeReadWarning, match="nibabel: sizeof_hdr should be 348"):
        volume = read_volume(target)
    np.testing.assert_array_equal(volume.data, files.ramp())
    assert capfd.readouterr().err == ""


def test_a_data_offset_inside_the_header_is_refused(tmp_path, files):
    path = files.nifti(tmp_path / "o.nii.gz", files.ramp())
    raw = bytearray(gzip.decompress(path.read_bytes()))
    raw[108:112] = np.array([0.0], "<f4").tobytes()  # vox_offset
    path.write_bytes(gzip.compress(bytes(raw)))
    with pytest.raises(VolumeReadError, match=r"vox_offset 0\.0 lies inside the 348-byte header"):
        read_volume(path)


def test_negative_dims_are_refused(tmp_path, files):
    path = files.nifti(tmp_path / "d.nii", files.ramp())
    raw = bytearray(path.read_bytes())
    raw[42:44] = np.array([-5], "<i2").tobytes()  # dim[1]
    path.write_bytes(bytes(raw))
    with pytest.raises(VolumeReadError, match=r"dims -5×3×4 include a size below 1"):
        read_volume(path)
