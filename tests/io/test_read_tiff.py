"""TIFF stack reader: multi-page files, folders of numbered slices, spacing, bad files."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.io import VolumeReadError, VolumeReadWarning, read_volume


def test_multi_page_file_pages_are_z_slices(tmp_path, files):
    data = files.ramp((4, 3, 5), "u2")
    volume = read_volume(files.tiff(tmp_path / "s.tif", data))
    np.testing.assert_array_equal(volume.data, data)
    assert volume.metadata["format"] == "TIFF stack"
    assert volume.spacing == (1.0, 1.0, 1.0)


def test_spacing_option(tmp_path, files):
    path = files.tiff(tmp_path / "s.tiff", files.ramp())
    assert read_volume(path, spacing=(0.5, 0.5, 2)).spacing == (0.5, 0.5, 2.0)
    with pytest.raises(VolumeReadError, match="three positive numbers"):
        read_volume(path, spacing=(0.5, 0, 2))


def test_imagej_metadata_gives_the_spacing(tmp_path, files):
    data = files.ramp((4, 3, 5), "u1")
    path = files.tiff(
        tmp_path / "ij.tif",
        data,
        imagej=True,
        resolution=(1 / 0.25, 1 / 0.5),
        metadata={"spacing": 3.0},
    )
    assert read_volume(path).spacing == pytest.approx((0.25, 0.5, 3.0))


def test_single_page_is_one_slice(tmp_path, files):
    data = files.ramp((1, 3, 5), "f4")
    volume = read_volume(files.tiff(tmp_path / "p.tif", data[0]))
    assert volume.shape_xyz == (5, 3, 1)


def test_folder_of_numbered_slices_in_number_order(tmp_path, files):
    data = files.ramp((11, 3, 5), "u1")
    for z in range(11):
        files.tiff(tmp_path / f"slice_{z + 1}.tif", data[z])
    progress = []
    volume = read_volume(tmp_path, progress=progress.append)
    np.testing.assert_array_equal(volume.data, data)  # slice_2 before slice_10
    assert progress[-1] == 1.0


def test_folder_slices_must_match(tmp_path, files):
    files.tiff(tmp_path / "a1.tif", files.ramp((1, 3, 5))[0])
    files.tiff(tmp_path / "a2.tif", files.ramp((1, 4, 5))[0])
    with pytest.raises(VolumeReadError, match=r"a2\.tif: slice of 5×4 uint8"):
        read_volume(tmp_path)


def test_colour_tiff_is_refused(tmp_path, files):
    rgb = np.stack([files.ramp((2, 3, 5))] * 3, axis=-1)
    path = files.tiff(tmp_path / "rgb.tif", rgb, photometric="rgb")
    with pytest.raises(VolumeReadError, match="colour TIFF"):
        read_volume(path)


def test_truncated_tiff(tmp_path, files):
    path = files.tiff(tmp_path / "t.tif", files.ramp((8, 16, 16), "u2"))
    path.write_bytes(path.read_bytes()[:-2000])
    with pytest.raises(VolumeReadError, match=r"t\.tif"):
        read_volume(path)


@pytest.mark.parametrize(
    "options",
    [
        {"compression": "zlib"},
        {"compression": "zlib", "rowsperstrip": 3},
        {"compression": "zlib", "tile": (16, 16)},
        {"compression": "zlib", "predictor": True},
    ],
    ids=["one strip", "strips", "tiles", "predictor"],
)
def test_deflate_pages_pass_the_size_checks(tmp_path, files, options):
    data = files.ramp((3, 20, 40), "u2") * 7
    volume = read_volume(files.tiff(tmp_path / "z.tif", data, **options))
    np.testing.assert_array_equal(volume.data, data)


def test_tifffile_warnings_are_volume_read_warnings(tmp_path, files, monkeypatch):
    import warnings

    import tifffile

    path = files.tiff(tmp_path / "w.tif", files.ramp())
    real = tifffile.TiffFile.series.func

    def warning_series(tif):
        warnings.warn("a tifffile warning", UserWarning, stacklevel=1)
        return real(tif)

    monkeypatch.setattr(tifffile.TiffFile, "series", property(warning_series))
    with pytest.warns(VolumeReadWarning, match=r"w\.tif: tifffile: a tifffile warning"):
        read_volume(path)
