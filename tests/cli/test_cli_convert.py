"""``volvis convert``: a volume to an OME-Zarr pyramid that volvis (and NGFF readers) open."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import zarr
from tests.cli.conftest import blob

from volvis.analysis.downsample import halve
from volvis.io import omezarr_write, read_volume
from volvis.io.omezarr_write import pyramid_shapes, write_omezarr
from volvis.model import Volume


def test_a_converted_volume_reads_back_level_by_level(volvis, npy_volume, tmp_path):
    store = tmp_path / "blob.ome.zarr"
    result = volvis("convert", npy_volume, store, "--chunk", "8")
    assert result.code == 0, result.err
    assert "3 levels (22×18×14, 11×9×7, 6×5×4), uint8" in result.out
    data = blob()
    finest = read_volume(store, level=0)
    np.testing.assert_array_equal(finest.data, data)
    assert finest.sha256 == Volume(data).sha256
    np.testing.assert_array_equal(read_volume(store, level=1).data, halve(data))
    np.testing.assert_array_equal(read_volume(store, level=2).data, halve(halve(data)))
    info = volvis("info", store)
    assert info.code == 0 and "level 2" in info.out and "6×5×4" in info.out


def test_each_level_covers_the_same_space_in_the_volume_s_unit(tmp_path):
    volume = Volume(
        blob(), spacing=(0.5, 0.75, 2.0), origin=(1.0, -2.0, 3.0), metadata={"spacing_unit": "mm"}
    )
    store = write_omezarr(volume, tmp_path / "ct.ome.zarr", chunk=8)
    coarse = read_volume(store, level=1)
    assert coarse.spacing == pytest.approx((1.0, 1.5, 4.0))
    assert coarse.origin == pytest.approx((1.25, -1.625, 4.0))  # a block's centre
    assert coarse.length_unit == "mm" and read_volume(store, level=0).origin == (1.0, -2.0, 3.0)
    group = zarr.open_group(store, mode="r")
    assert group["0"].chunks == (8, 8, 8) and group.attrs["ome"]["version"] == "0.5"


def test_the_pyramid_halves_until_a_level_fits_one_chunk():
    assert pyramid_shapes((134, 512, 512), 64) == [
        (134, 512, 512),
        (67, 256, 256),
        (34, 128, 128),
        (17, 64, 64),
    ]
    assert pyramid_shapes((10, 10, 10), 64) == [(10, 10, 10)]


def test_an_existing_store_is_never_replaced(volvis, npy_volume, tmp_path):
    store = tmp_path / "taken.ome.zarr"
    store.mkdir()
    (store / "keep.txt").write_text("mine")
    result = volvis("convert", npy_volume, store)
    assert result.code == 2
    assert (
        result.err.strip()
        == f"volvis: error: {store}: already exists; choose another name or remove it first"
    )
    assert (store / "keep.txt").read_text() == "mine"


def test_an_interrupted_conversion_leaves_no_store(monkeypatch, tmp_path):
    def interrupted(_data):
        raise KeyboardInterrupt

    monkeypatch.setattr(omezarr_write, "halve", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_omezarr(Volume(blob()), tmp_path / "cut.ome.zarr", chunk=8)
    assert list(tmp_path.iterdir()) == [], "neither the store nor its partial folder"


def test_levels_written_chunk_by_chunk_equal_the_whole_volume_halved(tmp_path):
    data = np.random.default_rng(4).integers(0, 4000, size=(37, 30, 23)).astype(np.uint16)
    store = write_omezarr(Volume(data), tmp_path / "odd.ome.zarr", chunk=5)
    group = zarr.open_group(store, mode="r")
    level = data
    for number in range(len(pyramid_shapes(data.shape, 5))):
        np.testing.assert_array_equal(group[str(number)][...], level)
        level = halve(level)


def _write_raw(path, data):
    path = path.with_name(f"{path.stem}_64x60x50_uint16.raw")
    data.tofile(path)
    return path


def _write_npy(path, data):
    np.save(path.with_suffix(".npy"), data)
    return path.with_suffix(".npy")


def _write_tiff(path, data):
    import tifffile

    tifffile.imwrite(path.with_suffix(".tif"), data, photometric="minisblack")
    return path.with_suffix(".tif")


def _write_dicom_series(path, data):
    from tests.io.conftest import write_dicom_series

    write_dicom_series(path, data, intercept=0.0)
    return path


def _write_tiff_slices(path, data):
    import tifffile

    path.mkdir()
    for z, image in enumerate(data):
        tifffile.imwrite(path / f"slice_{z:03d}.tif", image, photometric="minisblack")
    return path


def _write_compressed_tiff(path, data):
    import tifffile

    tifffile.imwrite(path.with_suffix(".tif"), data, photometric="minisblack",
                     compression="zlib")  # fmt: skip
    return path.with_suffix(".tif")


@pytest.mark.parametrize(
    "write",
    [_write_raw, _write_npy, _write_tiff, _write_dicom_series, _write_tiff_slices,
     _write_compressed_tiff],
    ids=["raw", "npy", "tiff", "dicom", "tiff-slices", "zlib-tiff"],
)  # fmt: skip
def test_an_input_larger_than_memory_streams_through_convert(volvis, monkeypatch, tmp_path, write):
    """Files are mapped; series and compressed files are decoded slice by slice into a
    temporary file's mapping, each slice let go once filled."""
    from volvis.io import common

    data = np.random.default_rng(5).integers(0, 4000, size=(50, 60, 64)).astype(np.uint16)
    path = write(tmp_path / "big", data)
    monkeypatch.setattr(common, "usable_memory_bytes", lambda: data.nbytes // 10)
    refused = volvis("info", path)
    assert refused.code == 2
    assert "`volvis convert` streams it into an OME-Zarr pyramid" in refused.err
    result = volvis("convert", path, tmp_path / "big.ome.zarr", "--chunk", "16")
    assert result.code == 0, result.err
    monkeypatch.undo()
    np.testing.assert_array_equal(read_volume(tmp_path / "big.ome.zarr", level=0).data, data)


def test_a_series_needs_the_disk_it_streams_through(volvis, monkeypatch, tmp_path):
    import shutil

    from volvis.io import common

    data = np.zeros((12, 40, 48), np.uint16)
    path = _write_tiff_slices(tmp_path / "series", data)
    monkeypatch.setattr(common, "usable_memory_bytes", lambda: data.nbytes // 10)
    monkeypatch.setattr(common.shutil, "disk_usage", lambda _folder: shutil._ntuple_diskusage(
        10**6, 10**6 - 100, 100))  # fmt: skip
    result = volvis("convert", path, tmp_path / "series.ome.zarr")
    assert result.code == 2 and "of disk in" in result.err and "TMPDIR" in result.err
    assert not (tmp_path / "series.ome.zarr").exists()


def test_converting_a_mapped_file_takes_memory_for_chunks_not_for_the_volume(volvis, tmp_path):
    import tracemalloc

    for side in (24, 128):  # the first loads the codecs and zarr's machinery
        raw = tmp_path / f"cube_{side}x{side}x{side}_uint16.raw"
        data = np.random.default_rng(side).integers(0, 4000, (side,) * 3).astype(np.uint16)
        data.tofile(raw)
        tracemalloc.start()
        try:
            result = volvis("convert", raw, tmp_path / f"cube{side}.ome.zarr", "--chunk", "16")
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert result.code == 0, result.err
    # Measured: 0.4-0.6 MiB for this 4 MiB volume (a few 8 KiB chunks, zarr's buffers).
    assert peak < data.nbytes / 4, f"{peak:,} bytes traced for {data.nbytes:,} of voxels"


def test_a_big_endian_raw_file_is_not_mapped_and_so_must_fit_memory(volvis, monkeypatch, tmp_path):
    from volvis.io import common

    data = np.arange(50 * 60 * 64, dtype=">u2").reshape(50, 60, 64) % 4000
    raw = tmp_path / "swapped.raw"
    data.astype(">u2").tofile(raw)
    monkeypatch.setattr(common, "usable_memory_bytes", lambda: data.nbytes // 10)
    shape = ("--shape", "64", "60", "50", "--dtype", ">u2")
    result = volvis("convert", raw, tmp_path / "swapped.ome.zarr", *shape)
    assert result.code == 2  # swapping bytes would copy the whole volume: refused, not mapped
    assert "more than the" in result.err and not (tmp_path / "swapped.ome.zarr").exists()


def _resident_file_bytes() -> int:
    """The process's resident file-backed memory (Linux ``RssFile``)."""
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("RssFile:"):
                return int(line.split()[1]) * 1024
    pytest.skip("the platform does not report RssFile")


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux's /proc")
def test_a_mapped_file_s_pages_are_let_go_once_read_and_written(tmp_path):
    from volvis.io.common import mapped_reads

    data = np.random.default_rng(6).integers(0, 4000, (256, 256, 256)).astype(np.uint16)
    raw = tmp_path / "cube_256x256x256_uint16.raw"
    data.tofile(raw)
    del data
    start = _resident_file_bytes()
    with mapped_reads():
        volume = read_volume(raw)  # its extremes are found slab by slab
    read = _resident_file_bytes()
    write_omezarr(volume, tmp_path / "cube.ome.zarr", chunk=32)
    written = _resident_file_bytes()
    size = volume.nbytes  # 32 MiB
    assert read - start < size / 4, f"reading kept {(read - start) / 2**20:.0f} MiB resident"
    assert written - read < size / 4, f"writing kept {(written - read) / 2**20:.0f} MiB resident"


def test_a_converted_scan_keeps_which_way_the_patient_lies(volvis, tmp_path):
    data = np.random.default_rng(7).integers(0, 4000, size=(12, 40, 48)).astype(np.uint16)
    series = _write_dicom_series(tmp_path / "series", data)
    assert volvis("convert", series, tmp_path / "scan.ome.zarr").code == 0
    original, converted = read_volume(series), read_volume(tmp_path / "scan.ome.zarr")
    assert original.patient_axes is not None
    np.testing.assert_array_equal(converted.patient_axes, original.patient_axes)
    group = zarr.open_group(tmp_path / "scan.ome.zarr", mode="r+")
    group.attrs["volvis"] = {"patient_axes": [[1, 0], [0, 1]]}  # not three rows of three
    assert read_volume(tmp_path / "scan.ome.zarr").patient_axes is None
