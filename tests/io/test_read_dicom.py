"""DICOM series reader: slice order, rescaling, spacing, series choice, bad folders."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.io import VolumeReadError, VolumeReadWarning, read_volume


def _ct(files, shape=(5, 4, 6)):
    """Stored 12-bit values 0..4095 that differ from slice to slice."""
    return (files.ramp(shape, "u2") * 20) % 4096


def test_shuffled_files_are_sorted_by_position_and_rescaled_to_int16(tmp_path, files):
    stored = _ct(files)
    files.dicom(tmp_path / "ct", stored, order=[3, 0, 4, 1, 2])
    (tmp_path / "ct" / "README.txt").write_text("not a DICOM file")
    progress = []
    volume = read_volume(tmp_path / "ct", progress=progress.append)
    assert volume.data.dtype == np.int16
    np.testing.assert_array_equal(volume.data, stored.astype(np.int16) - 1000)
    assert volume.spacing == pytest.approx((0.5, 0.75, 2.0))
    assert volume.origin == pytest.approx((-10.0, 20.0, 100.0))
    assert volume.metadata["format"] == "DICOM series"
    assert volume.metadata["slices"] == 5
    assert volume.length_unit == "mm"
    assert volume.name == "ct"
    assert progress == sorted(progress) and progress[-1] == 1.0


def test_the_patient_axes_follow_the_orientation_and_the_sorted_slices(tmp_path, files):
    import pydicom

    stored = _ct(files)
    for path in files.dicom(tmp_path / "sagittal", stored, order=[3, 0, 4, 1, 2]):
        dataset = pydicom.dcmread(path)
        dataset.ImageOrientationPatient = [0, 1, 0, 0, 0, -1]  # rows along P, columns along I
        dataset.ImagePositionPatient = [-2.0 * (dataset.InstanceNumber - 1), 20.0, 100.0]
        dataset.save_as(path)
    volume = read_volume(tmp_path / "sagittal")
    np.testing.assert_array_equal(volume.data, stored.astype(np.int16) - 1000)
    # The slice normal P × I points R, and the slices go that way (x falls slice by slice).
    np.testing.assert_array_equal(volume.patient_axes, [[0, 1, 0], [0, 0, -1], [-1, 0, 0]])
    files.dicom(tmp_path / "unplaced", stored, positions=False)
    assert read_volume(tmp_path / "unplaced").patient_axes is None


def test_a_single_file_reads_its_whole_series(tmp_path, files):
    stored = _ct(files)
    paths = files.dicom(tmp_path / "ct", stored)
    volume = read_volume(paths[2])
    assert volume.shape_xyz == (6, 4, 5)


def test_fractional_rescale_gives_float32(tmp_path, files):
    stored = _ct(files)
    files.dicom(tmp_path / "ct", stored, slope=0.5, intercept=-10.0)
    volume = read_volume(tmp_path / "ct")
    assert volume.data.dtype == np.float32
    np.testing.assert_allclose(volume.data, stored * 0.5 - 10.0)


def test_identity_rescale_keeps_the_stored_type(tmp_path, files):
    stored = _ct(files)
    files.dicom(tmp_path / "ct", stored, intercept=0.0)
    volume = read_volume(tmp_path / "ct")
    assert volume.data.dtype == np.uint16
    np.testing.assert_array_equal(volume.data, stored)


def test_without_positions_instance_numbers_give_the_order(tmp_path, files):
    stored = _ct(files)
    files.dicom(tmp_path / "ct", stored, order=[4, 2, 0, 1, 3], positions=False)
    volume = read_volume(tmp_path / "ct")
    np.testing.assert_array_equal(volume.data, stored.astype(np.int16) - 1000)
    assert volume.spacing[2] == pytest.approx(2.0)  # SliceThickness


def test_the_largest_series_is_read_with_a_warning(tmp_path, files):
    files.dicom(tmp_path / "mixed", _ct(files, (5, 4, 6)))
    small = files.dicom(tmp_path / "other", _ct(files, (2, 4, 6)))
    for index, path in enumerate(small):
        path.rename(tmp_path / "mixed" / f"small{index}.dcm")
    with pytest.warns(VolumeReadWarning, match="holds 2 series; reading the largest"):
        volume = read_volume(tmp_path / "mixed")
    assert volume.shape_xyz == (6, 4, 5)
    assert read_volume(tmp_path / "mixed" / "small0.dcm").shape_xyz == (6, 4, 2)


def test_uneven_slice_distances_warn(tmp_path, files):
    stored = _ct(files)
    paths = files.dicom(tmp_path / "ct", stored)
    import pydicom

    moved = pydicom.dcmread(paths[4])
    moved.ImagePositionPatient = [-10.0, 20.0, 108.5]  # 2.5 mm on, not a gap (> 1.5 × 2 mm)
    moved.save_as(paths[4])
    with pytest.warns(VolumeReadWarning, match="slice distances vary from 2 to 2.5 mm"):
        read_volume(tmp_path / "ct")


#: (group, element) and VR of two integer-string elements, as explicit VR little endian writes them.
@pytest.mark.parametrize(
    ("keyword", "tag"),
    [("InstanceNumber", b"\x20\x00\x13\x00IS"), ("NumberOfFrames", b"\x28\x00\x08\x00IS")],
)
def test_a_count_that_is_not_a_whole_number_is_refused(tmp_path, files, keyword, tag):
    written = files.dicom(tmp_path / "ct", _ct(files), positions=False)
    if keyword == "NumberOfFrames":
        import pydicom

        dataset = pydicom.dcmread(written[2])
        dataset.NumberOfFrames = 1
        dataset.save_as(written[2])
    raw = written[2].read_bytes()
    at = raw.index(tag) + len(tag)
    length = int.from_bytes(raw[at : at + 2], "little")
    written[2].write_bytes(raw[:at] + b"\x04\x00inf " + raw[at + 2 + length :])
    with pytest.raises(VolumeReadError, match=f"{keyword} 'inf' is not a whole number"):
        read_volume(tmp_path / "ct")


def test_two_images_at_one_position_are_refused(tmp_path, files):
    stored = _ct(files, (2, 4, 6))
    files.dicom(tmp_path / "ct", stored, order=[0, 0])
    with pytest.raises(VolumeReadError, match="share one slice position"):
        read_volume(tmp_path / "ct")


def test_slices_of_different_sizes_are_refused(tmp_path, files):
    uid = "1.2.3.4.5"
    files.dicom(tmp_path / "a", _ct(files, (2, 4, 6)), series_uid=uid)
    other = files.dicom(tmp_path / "b", _ct(files, (2, 5, 6)), series_uid=uid, first_instance=3)
    for index, path in enumerate(other):
        path.rename(tmp_path / "a" / f"z{index}.dcm")
    with pytest.raises(VolumeReadError, match="differ in size"):
        read_volume(tmp_path / "a")


def test_a_folder_without_images_is_refused(tmp_path):
    folder = tmp_path / "empty"
    folder.mkdir()
    (folder / "notes.dcm").write_text("no DICOM here")
    with pytest.raises(VolumeReadError, match="no DICOM image files"):
        read_volume(folder)


@pytest.mark.parametrize("shape", [(5, 4, 6), (3, 64, 64)], ids=["header cut", "pixels cut"])
def test_a_truncated_slice_names_its_file(tmp_path, files, shape):
    paths = files.dicom(tmp_path / "ct", _ct(files, shape))
    paths[1].write_bytes(paths[1].read_bytes()[:-300])
    with pytest.raises(VolumeReadError, match=r"slice001\.dcm"):
        read_volume(tmp_path / "ct")


def test_a_constant_series_is_refused(tmp_path, files):
    files.dicom(tmp_path / "ct", np.full((3, 4, 6), 24, "u2"))
    with pytest.raises(VolumeReadError, match="same value"):
        read_volume(tmp_path / "ct")


def test_series_option_picks_one_series(tmp_path, files):
    files.dicom(tmp_path / "two", _ct(files, (5, 4, 6)))
    for index, path in enumerate(
        files.dicom(tmp_path / "b", _ct(files, (2, 4, 6)), series_uid="1.2.3.99")
    ):
        path.rename(tmp_path / "two" / f"b{index}.dcm")
    volume = read_volume(tmp_path / "two", series="1.2.3.99")
    assert volume.shape_xyz == (6, 4, 2)
    with pytest.raises(VolumeReadError, match=r"no images of series '9\.9'"):
        read_volume(tmp_path / "two", series="9.9")


def test_one_multi_frame_file_is_a_volume(tmp_path, files):
    import pydicom

    stored = _ct(files)
    first = files.dicom(tmp_path / "single", stored[:1], slope=2.0, intercept=-1024.0)[0]
    dataset = pydicom.dcmread(first)
    dataset.NumberOfFrames = stored.shape[0]
    dataset.SpacingBetweenSlices = 1.25
    dataset.PixelData = stored.astype("<u2").tobytes()
    dataset.save_as(first)
    volume = read_volume(first)
    assert volume.shape_xyz == (6, 4, 5)
    assert volume.data.dtype == np.int16
    np.testing.assert_array_equal(volume.data, stored.astype(np.int16) * 2 - 1024)
    assert volume.spacing == pytest.approx((0.5, 0.75, 1.25))


def test_slices_whose_pixel_data_is_read_later_from_the_file_decode(tmp_path, files):
    """Pixel data over pydicom's deferral size (4 KB here) is read back from the file later."""
    data = np.arange(3 * 64 * 64, dtype=np.uint16).reshape(3, 64, 64) % 4000
    files.dicom(tmp_path / "ct", data, intercept=0.0)
    volume = read_volume(tmp_path / "ct")
    assert np.array_equal(volume.data, data.astype(volume.data.dtype))
