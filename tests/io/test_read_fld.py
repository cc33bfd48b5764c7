"""AVS field (.fld) reader: inline and external data, every type, geometry, bad headers, fuzzing."""

from __future__ import annotations

import contextlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from volvis.io import VolumeReadError, VolumeReadWarning, read_volume
from volvis.io.fld import read_fld


@pytest.mark.parametrize("dtype", ["u1", "u2", "i4", "f4", "f8"])
def test_inline_types_read_back_exactly(tmp_path, files, dtype):
    data = files.ramp((4, 3, 5), dtype)
    volume = read_volume(files.fld(tmp_path / "v.fld", data))
    assert volume.shape_xyz == (5, 3, 4)
    assert volume.data.dtype == np.dtype(dtype)
    np.testing.assert_array_equal(volume.data, data)
    assert volume.metadata["format"] == "AVS field"
    assert volume.name == "v.fld"


def test_short_is_unsigned_like_volvis_unless_min_val_is_negative(tmp_path, files):
    data = np.array([0, 40000, 7, 65535] * 6, "<u2").reshape(2, 3, 4)
    unsigned = read_volume(files.fld(tmp_path / "u.fld", data))
    assert unsigned.data.dtype == np.uint16 and unsigned.value_range == (0, 65535)
    signed = read_volume(files.fld(tmp_path / "s.fld", data, extra="min_val=-100"))
    assert signed.data.dtype == np.int16
    assert signed.value_range == (-25536, 7)


def test_crlf_comments_and_trailer_are_handled(tmp_path, files):
    data = files.ramp((3, 4, 5))
    path = files.fld(
        tmp_path / "c.fld", data, newline="\r\n", trailer=np.arange(6, dtype="<f4").tobytes()
    )
    np.testing.assert_array_equal(read_volume(path).data, data)


def test_spacing_and_origin_come_from_the_extents(tmp_path, files):
    data = files.ramp((5, 3, 9))
    extent = ([10.0, -2.0, 0.0], [26.0, 2.0, 8.0])
    volume = read_volume(files.fld(tmp_path / "e.fld", data, extent=extent))
    assert volume.spacing == pytest.approx((2.0, 2.0, 2.0))
    assert volume.origin == pytest.approx((10.0, -2.0, 0.0))


def test_spacing_is_one_along_an_axis_of_one_voxel(tmp_path, files):
    data = files.ramp((1, 3, 5))
    volume = read_volume(files.fld(tmp_path / "e.fld", data, extent=([0, 0, 5], [8, 4, 5])))
    assert volume.spacing == pytest.approx((2.0, 2.0, 1.0))


def test_two_dimensional_field_is_one_slice(tmp_path):
    header = "# AVS field file\nndim=2\ndim1=4\ndim2=3\nveclen=1\ndata=byte\nfield=uniform\n"
    path = tmp_path / "slice.fld"
    path.write_bytes(header.encode() + b"\x0c\x0c" + bytes(range(12)))
    volume = read_volume(path)
    assert volume.shape_xyz == (4, 3, 1)
    np.testing.assert_array_equal(volume.data[0], np.arange(12).reshape(3, 4))


def _external_header(name: str, extra: str = "") -> str:
    return (
        "# AVS field file\nndim=3\ndim1=4\ndim2=3\ndim3=2\nveclen=1\ndata=short\nfield=uniform\n"
        f"variable 1 file = {name} filetype=binary {extra}\n"
    )


def test_external_binary_data_relative_to_the_header(tmp_path, files):
    data = files.ramp((2, 3, 4), "u2")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "vox.bin").write_bytes(b"HDR!" + data.astype("<u2").tobytes())
    header = tmp_path / "sub" / "ext.fld"
    header.write_text(_external_header("vox.bin", "skip=4"))
    np.testing.assert_array_equal(read_volume(header).data, data)


def test_external_offset_and_stride_pick_interleaved_values(tmp_path, files):
    data = files.ramp((2, 3, 4), "u2")
    interleaved = np.stack([np.full(data.size, 9999, "<u2"), data.ravel()], axis=1)
    (tmp_path / "pairs.bin").write_bytes(interleaved.astype("<u2").tobytes())
    header = tmp_path / "pairs.fld"
    header.write_text(_external_header("pairs.bin", "offset=1 stride=2"))
    np.testing.assert_array_equal(read_volume(header).data, data)


def test_external_ascii_data(tmp_path, files):
    data = files.ramp((2, 3, 4), "u2")
    (tmp_path / "vox.txt").write_text("a title line\n" + "\n".join(map(str, data.ravel())))
    header = tmp_path / "asc.fld"
    header.write_text(_external_header("vox.txt", "skip=1").replace("binary", "ascii"))
    np.testing.assert_array_equal(read_volume(header).data, data)


def test_non_uniform_field_warns_that_coordinates_are_ignored(tmp_path, files):
    path = files.fld(tmp_path / "r.fld", files.ramp(), extra="field=rectilinear")
    with pytest.warns(VolumeReadWarning, match="coordinates are ignored"):
        read_volume(path)


@pytest.mark.parametrize(
    ("extra", "problem"),
    [
        ("data=complex", "unknown data type data='complex'"),
        ("veclen=3", "veclen=3"),
        ("ndim=4", "ndim=4"),
        ("dim2=abc", "dim2='abc' is not a whole number"),
        ("field=curvy", "field='curvy' is unknown"),
        ("this line has no equals sign", "is not key=value"),
        ("min_ext=0 0 0\nmax_ext=0 1 1", "spacing 0 along axis 1"),
        ("dim3=0", "at least 1"),
    ],
)
def test_bad_header_fields_name_the_problem(tmp_path, files, extra, problem):
    path = files.fld(tmp_path / "bad.fld", files.ramp(), extra=extra)
    with pytest.raises(VolumeReadError, match=problem) as caught:
        read_volume(path)
    assert caught.value.path == str(path)


def test_header_dims_larger_than_the_data_is_truncated(tmp_path, files):
    path = files.fld(tmp_path / "t.fld", files.ramp((4, 3, 5)))
    path.write_bytes(path.read_bytes()[:-7])
    with pytest.raises(VolumeReadError, match="truncated: 5×3×4 uint8 needs 60 bytes"):
        read_volume(path)


def test_missing_form_feeds_and_no_variable_line_is_no_data(tmp_path):
    path = tmp_path / "nodata.fld"
    path.write_text("# AVS field file\nndim=3\ndim1=2\ndim2=2\ndim3=2\ndata=byte\n")
    with pytest.raises(VolumeReadError, match="no data"):
        read_volume(path)


def test_missing_external_file_is_named(tmp_path):
    path = tmp_path / "ext.fld"
    path.write_text(_external_header("gone.bin"))
    with pytest.raises(VolumeReadError, match=r"external data file 'gone\.bin' does not exist"):
        read_volume(path)


def test_wrong_magic_is_refused(tmp_path, files):
    path = files.fld(tmp_path / "m.fld", files.ramp())
    path.write_bytes(b"# XYZ" + path.read_bytes()[5:])
    with pytest.raises(VolumeReadError, match="not an AVS field file"):
        read_volume(path)


def test_dims_beyond_physical_memory_are_refused_before_reading(tmp_path, files):
    path = files.fld(
        tmp_path / "big.fld", files.ramp(), extra="dim1=100000\ndim2=100000\ndim3=100000"
    )
    with pytest.raises(VolumeReadError, match="of memory free for it now"):
        read_volume(path)


def _fld_text(lines: list[str]) -> str:
    return "# AVS field file\n" + "\n".join(lines) + "\n"


_KEYS = ["ndim", "dim1", "dim2", "dim3", "veclen", "data", "field", "min_ext", "max_ext", "min_val"]
_VALUES = st.one_of(
    st.integers(-5, 10**13).map(str),
    st.sampled_from(["byte", "short", "integer", "float", "double", "uniform", "xdr_float", ""]),
    st.floats(allow_nan=True).map(str),
    st.text(max_size=12),
)
_LINES = st.one_of(
    st.tuples(st.sampled_from(_KEYS), st.sampled_from(["=", " = ", "=="]), _VALUES).map("".join),
    st.text(max_size=30),
    st.builds(lambda v: f"variable 1 file={v} filetype=binary skip=2", st.text(max_size=8)),
)


@pytest.mark.filterwarnings("ignore::volvis.io.VolumeReadWarning")
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    lines=st.lists(_LINES, max_size=12),
    separator=st.sampled_from([b"\x0c\x0c", b"\x0c", b""]),
    body=st.binary(max_size=200),
)
def test_fuzzed_headers_give_a_volume_or_a_volume_read_error(
    tmp_path_factory, lines, separator, body
):
    path = tmp_path_factory.getbasetemp() / "fuzz.fld"
    path.write_bytes(_fld_text(lines).encode("utf-8", "replace") + separator + body)
    try:
        decoded = read_fld(path)
    except VolumeReadError as exc:
        assert str(exc).startswith(f"{path}: ")
    else:
        assert decoded.data.ndim == 3
    with contextlib.suppress(VolumeReadError):  # the entry point adds only the final checks
        read_volume(path)


_SMALL_OR_HUGE = st.one_of(st.integers(1, 6), st.integers(1, 6), st.integers(-3, 10**13))
_REQUIRED = {
    "ndim": st.sampled_from(["3", "3", "3", "2", "4", "0", "-1", "three"]),
    "dim1": _SMALL_OR_HUGE.map(str),
    "dim2": _SMALL_OR_HUGE.map(str),
    "dim3": _SMALL_OR_HUGE.map(str),
    "data": st.sampled_from(["byte", "short", "integer", "float", "double", "xdr_double", "bit"]),
}
_OPTIONAL = {
    "veclen": st.sampled_from(["1", "1", "2", "x"]),
    "field": st.sampled_from(["uniform", "uniform", "rectilinear", "curvilinear"]),
    "min_ext": st.lists(st.floats(-1e3, 1e3), max_size=4).map(lambda v: " ".join(map(str, v))),
    "max_ext": st.lists(st.floats(allow_nan=True), max_size=4).map(lambda v: " ".join(map(str, v))),
    "min_val": st.sampled_from(["0", "-1", "junk"]),
}
_STRUCTURED = st.fixed_dictionaries(_REQUIRED, optional=_OPTIONAL).map(
    lambda fields: [f"{key} = {value}  # comment" for key, value in fields.items()]
)
_RARE_JUNK = st.one_of(
    st.just([]), st.just([]), st.just([]), st.lists(_LINES, min_size=1, max_size=1)
)


@pytest.mark.filterwarnings("ignore::volvis.io.VolumeReadWarning")
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    lines=_STRUCTURED,
    junk=_RARE_JUNK,
    separator=st.sampled_from([b"\x0c\x0c", b""]),
    body=st.binary(max_size=300),
)
def test_fuzzed_plausible_headers_give_a_volume_or_a_volume_read_error(
    tmp_path_factory, lines, junk, separator, body
):
    path = tmp_path_factory.getbasetemp() / "plausible.fld"
    text = _fld_text(lines + junk).replace("\n", "\r\n")
    path.write_bytes(text.encode("utf-8", "replace") + separator + body)
    try:
        decoded = read_fld(path)
    except VolumeReadError as exc:
        assert exc.path == str(path)
    else:
        assert decoded.data.ndim == 3
        assert decoded.data.nbytes <= len(body)


@settings(max_examples=100, deadline=None)
@given(
    ndim=st.integers(2, 3), dims=st.lists(st.integers(1, 6), min_size=3, max_size=3), data=st.data()
)
def test_fuzzed_valid_headers_read_every_voxel(tmp_path_factory, ndim, dims, data):
    count = int(np.prod(dims[:ndim]))
    values = data.draw(st.binary(min_size=count, max_size=count + 30))
    header = _fld_text(
        [f"ndim={ndim}", *(f"dim{i + 1}={d}" for i, d in enumerate(dims[:ndim])), "data=byte"]
    )
    path = tmp_path_factory.getbasetemp() / "valid.fld"
    path.write_bytes(header.encode() + b"\x0c\x0c" + values)
    decoded = read_fld(path)
    assert decoded.data.size == count
    assert decoded.data.tobytes() == values[:count]
