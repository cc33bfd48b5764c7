"""NRRD reader: attached and detached data, gzip, slice-file patterns and lists, geometry."""

from __future__ import annotations

import gzip

import numpy as np
import pytest

from volvis.io import VolumeReadError, read_volume


def _detached(path, sizes, data_file, *, type_="short", extra=""):
    path.write_text(
        f"NRRD0004\ntype: {type_}\ndimension: {len(sizes)}\nsizes: {' '.join(map(str, sizes))}\n"
        f"endian: little\nencoding: raw\n{extra}data file: {data_file}\n"
    )
    return path


def test_attached_raw(tmp_path, files):
    data = files.ramp((4, 3, 5), "i2") - 50
    volume = read_volume(files.nrrd(tmp_path / "a.nrrd", data))
    np.testing.assert_array_equal(volume.data, data)
    assert volume.data.dtype == np.int16
    assert volume.metadata["format"] == "NRRD"


def test_attached_gzip_with_spacings(tmp_path, files):
    data = files.ramp((4, 3, 5), "f4")
    path = files.nrrd(tmp_path / "g.nrrd", data, encoding="gzip", fields="spacings: 0.5 2 3")
    volume = read_volume(path)
    np.testing.assert_array_equal(volume.data, data)
    assert volume.spacing == (0.5, 2.0, 3.0)


def test_space_directions_give_spacing_and_space_origin_the_origin(tmp_path, files):
    fields = "space: left-posterior-superior\nspace directions: (0,0.7,0) (1.5,0,0) (0,0,-2)\n"
    fields += "space origin: (10,20,30)"
    volume = read_volume(files.nrrd(tmp_path / "d.nrrd", files.ramp(), fields=fields))
    assert volume.spacing == pytest.approx((0.7, 1.5, 2.0))
    assert volume.origin == pytest.approx((20.0, 10.0, -30.0))


def test_detached_gzip_file(tmp_path, files):
    data = files.ramp((4, 3, 5), "u1")
    (tmp_path / "v.raw.gz").write_bytes(gzip.compress(data.tobytes()))
    header = _detached(tmp_path / "v.nhdr", (5, 3, 4), "./v.raw.gz", type_="uchar")
    header.write_text(header.read_text().replace("encoding: raw", "encoding: gzip"))
    np.testing.assert_array_equal(read_volume(header).data, data)


def test_printf_pattern_of_slice_files_in_numeric_order(tmp_path, files):
    data = files.ramp((12, 3, 4), "i2")
    for z in range(12):
        (tmp_path / f"quarter.{z + 1}").write_bytes(data[z].astype("<i2").tobytes())
    header = _detached(tmp_path / "q.nhdr", (4, 3, 12), "quarter.%d 1 12 1")
    progress = []
    volume = read_volume(header, progress=progress.append)
    np.testing.assert_array_equal(volume.data, data)
    assert volume.metadata["data_files"] == 12
    assert len(progress) >= 12 and progress == sorted(progress) and progress[-1] == 1.0


def test_descending_pattern_with_explicit_subdim(tmp_path, files):
    data = files.ramp((4, 3, 5), "i2")
    for z in range(4):  # slice 0 is in f03, slice 3 in f00
        (tmp_path / f"f{3 - z:02d}").write_bytes(data[z].astype("<i2").tobytes())
    header = _detached(tmp_path / "s.nhdr", (5, 3, 4), "f%02d 3 0 -1 2")
    np.testing.assert_array_equal(read_volume(header).data, data)


def test_one_dimensional_slabs(tmp_path, files):
    data = files.ramp((2, 3, 5), "i2")
    rows = data.reshape(6, 5)
    for index, row in enumerate(rows):
        (tmp_path / f"row{index}").write_bytes(row.astype("<i2").tobytes())
    header = _detached(tmp_path / "r.nhdr", (5, 3, 2), "row%d 0 5 1 1")
    np.testing.assert_array_equal(read_volume(header).data, data)


def test_list_of_slice_files(tmp_path, files):
    data = files.ramp((3, 2, 4), "i2")
    names = ["b.dat", "a.dat", "c.dat"]
    for z, name in enumerate(names):
        (tmp_path / name).write_bytes(data[z].astype("<i2").tobytes())
    header = _detached(tmp_path / "l.nhdr", (4, 2, 3), "LIST\n" + "\n".join(names))
    np.testing.assert_array_equal(read_volume(header).data, data)


def test_a_single_channel_axis_is_dropped(tmp_path, files):
    data = files.ramp((3, 2, 4), "u1")
    (tmp_path / "c.raw").write_bytes(data.tobytes())
    header = _detached(
        tmp_path / "c.nhdr", (1, 4, 2, 3), "c.raw", type_="uchar", extra="spacings: nan 1 2 3\n"
    )
    volume = read_volume(header)
    assert volume.shape_xyz == (4, 2, 3)
    assert volume.spacing == (1.0, 2.0, 3.0)


def test_vector_data_is_refused(tmp_path, files):
    (tmp_path / "v.raw").write_bytes(bytes(range(72)))
    header = _detached(tmp_path / "v.nhdr", (3, 4, 2, 3), "v.raw", type_="uchar")
    with pytest.raises(VolumeReadError, match=r"4-D .* only a scalar 3-D volume"):
        read_volume(header)


@pytest.mark.parametrize(
    ("change", "problem"),
    [
        (("sizes: 5 3 4", "sizes: 5 3 9"), "truncated: 5×3×9 int16 needs 270 bytes"),
        (("sizes: 5 3 4", "sizes: 5 3 2"), "size mismatch"),
        (("type: int16", "type: complex"), "NRRD type 'complex' is not supported"),
        (("endian: little\n", ""), "endian"),
        (("NRRD0004", "NRRX0004"), "not a NRRD file"),
        (("dimension: 3", "dimension: 2"), "dimension: 2 but sizes has 3 entries"),
        (("sizes: 5 3 4", "sizes: 5 3 400000000000"), "of memory free for it now"),
        (("encoding: raw", "encoding: zip"), "cannot decode the NRRD data"),
    ],
)
def test_bad_attached_headers(tmp_path, files, change, problem):
    path = files.nrrd(tmp_path / "bad.nrrd", files.ramp((4, 3, 5), "i2"))
    path.write_bytes(path.read_bytes().replace(change[0].encode(), change[1].encode(), 1))
    with pytest.raises(VolumeReadError, match=problem):
        read_volume(path)


def test_missing_detached_data_file(tmp_path):
    header = _detached(tmp_path / "m.nhdr", (2, 2, 2), "nowhere.raw")
    with pytest.raises(VolumeReadError, match=r"data file 'nowhere\.raw' does not exist"):
        read_volume(header)


def test_missing_slice_file_of_a_pattern(tmp_path):
    for z in (1, 2):
        (tmp_path / f"s.{z}").write_bytes(bytes(8))
    header = _detached(tmp_path / "p.nhdr", (2, 2, 3), "s.%d 1 3 1")
    with pytest.raises(VolumeReadError, match=r"'s\.3' does not exist"):
        read_volume(header)


def test_pattern_count_must_match_the_sizes(tmp_path):
    header = _detached(tmp_path / "n.nhdr", (2, 2, 3), "s.%d 1 5 1")
    with pytest.raises(VolumeReadError, match="gives 5 files but the sizes need 3"):
        read_volume(header)


@pytest.mark.parametrize(
    ("sizes", "problem"),
    [
        ("5 3 8", "declares 120 bytes of data, but the gzip data inflates to only 60"),
        ("5 3 2", "inflates to more than the 30 bytes the header declares"),
    ],
)
def test_gzip_data_of_the_wrong_size_is_refused(tmp_path, files, monkeypatch, sizes, problem):
    import nrrd

    path = files.nrrd(tmp_path / "w.nrrd", files.ramp((4, 3, 5), "u1"), encoding="gzip")
    path.write_bytes(path.read_bytes().replace(b"sizes: 5 3 4", f"sizes: {sizes}".encode()))
    monkeypatch.setattr(nrrd, "read_data", None)  # pynrrd inflates without a cap: never used
    with pytest.raises(VolumeReadError, match=problem):
        read_volume(path)


@pytest.mark.parametrize("cut_bytes", [4, 40])  # in the gzip trailer, in the deflate data
def test_truncated_gzip_data(tmp_path, files, cut_bytes):
    path = files.nrrd(tmp_path / "t.nrrd", files.ramp((8, 8, 8), "f4"), encoding="gzip")
    path.write_bytes(path.read_bytes()[:-cut_bytes])
    with pytest.raises(VolumeReadError, match="truncated"):
        read_volume(path)


@pytest.mark.parametrize(
    ("fields", "unit"),
    [
        ('space: left-posterior-superior\nspace directions: (1,0,0) (0,1,0) (0,0,2)\n'
         'space units: "mm" "mm" "mm"', "mm"),
        ('spacings: 1 1 2\nunits: "um" "um" "um"', "um"),
        ('spacings: 1 1 2\nunits: "mm" "cm" "mm"', None),
        ("spacings: 1 1 2", None),
    ],
)  # fmt: skip
def test_the_spacing_unit_is_recorded_when_the_header_names_one(tmp_path, files, fields, unit):
    volume = read_volume(files.nrrd(tmp_path / "u.nrrd", files.ramp(), fields=fields))
    assert volume.metadata.get("spacing_unit") == unit


@pytest.mark.parametrize(
    ("space", "expected"),
    [
        ("left-posterior-superior", [[0, 1, 0], [1, 0, 0], [0, 0, -1]]),
        ("RAS", [[0, -1, 0], [-1, 0, 0], [0, 0, -1]]),
        ("scanner-xyz", None),
    ],
)
def test_a_patient_space_gives_the_patient_axes_in_lps(tmp_path, files, space, expected):
    fields = f"space: {space}\nspace directions: (0,0.7,0) (1.5,0,0) (0,0,-2)"
    volume = read_volume(files.nrrd(tmp_path / "p.nrrd", files.ramp(), fields=fields))
    if expected is None:
        assert volume.patient_axes is None
    else:
        np.testing.assert_allclose(volume.patient_axes, expected)
