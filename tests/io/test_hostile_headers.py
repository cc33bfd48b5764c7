"""Hostile headers (issue 13): bounded decompression and allocation, no reading outside the
header's folder. Every hostile file is built here; those that would expand to gigabytes are
read in a child process whose peak memory and time are measured."""

from __future__ import annotations

import bz2
import gzip
import json
import os
import re
import subprocess
import sys
import textwrap
import time
import tracemalloc
import zlib
from collections.abc import Callable
from pathlib import Path

import numcodecs
import numpy as np
import pytest
from tests.io.ngff_stores import write_ngff
from zarr.codecs import BloscCodec, GzipCodec

from volvis.io import VolumeReadError, VolumeReadWarning, read_volume
from volvis.io.nrrd import MAX_DATA_FILES

MIB = 2**20
#: What a child that imports volvis and reads one hostile file may use at its peak.
CHILD_PEAK_LIMIT_MIB = 200
#: ... and how long it may take, interpreter start included (generous: it takes about 2 s).
CHILD_WALL_LIMIT_S = 30
#: What a refusal that allocates nothing large may allocate (traced by tracemalloc).
CHEAP_PEAK_LIMIT_BYTES = 32 * MIB

#: Reads one file, prints its outcome and peak memory. The peak is the child's own VmHWM where
#: Linux tells it: ru_maxrss keeps the parent's peak across the exec of a vforked child.
_CHILD = textwrap.dedent(
    """
    import json, resource, sys, time
    from volvis.io import VolumeReadError, read_volume
    start = time.perf_counter()
    try:
        read_volume(sys.argv[1])
        outcome = "read"
    except VolumeReadError as exc:
        outcome = str(exc)
    peak_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    try:
        with open("/proc/self/status") as status:
            peak_kib = next(int(l.split()[1]) for l in status if l.startswith("VmHWM:"))
    except (OSError, StopIteration):
        pass
    print(json.dumps({"outcome": outcome, "peak_mib": peak_kib / 1024,
                      "read_s": time.perf_counter() - start}))
    """
)


def _read_in_child(path: Path) -> dict:
    """read_volume(path) in a fresh interpreter: its outcome, peak RSS (MiB) and wall time."""
    start = time.perf_counter()
    child = subprocess.run(
        [sys.executable, "-c", _CHILD, str(path)],
        capture_output=True,
        text=True,
        timeout=4 * CHILD_WALL_LIMIT_S,
        check=True,
    )
    result = json.loads(child.stdout.strip().splitlines()[-1])
    result["wall_s"] = time.perf_counter() - start
    return result


def _refused_cheaply(path: Path, problem: str) -> VolumeReadError:
    """Refused with ``problem`` before anything large is allocated."""
    tracemalloc.start()
    try:
        with pytest.raises(VolumeReadError, match=problem) as caught:
            read_volume(path)
        _, peak_bytes = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak_bytes < CHEAP_PEAK_LIMIT_BYTES
    return caught.value


# --- hostile data ---------------------------------------------------------------------------


def _flushed_deflate(inflated_bytes: int, wbits: int) -> tuple[bytes, bytes]:
    """A deflate stream of ``inflated_bytes`` zeros (whole MiB) without its trailer, and the
    trailer zlib wrote for the first two MiB. Each MiB is one fully flushed block, so all but
    the first are the same bytes: the stream costs what it holds, not what it inflates to."""
    chunk = bytes(MIB)
    packer = zlib.compressobj(9, zlib.DEFLATED, wbits)
    first = packer.compress(chunk) + packer.flush(zlib.Z_FULL_FLUSH)
    block = packer.compress(chunk) + packer.flush(zlib.Z_FULL_FLUSH)
    return first + block * (inflated_bytes // MIB - 1), packer.flush()


def gzip_bomb(inflated_bytes: int) -> bytes:
    """One valid gzip member of ``inflated_bytes`` zeros (a multiple of 1 MiB)."""
    stream, end = _flushed_deflate(inflated_bytes, 16 + zlib.MAX_WBITS)
    crc, chunk = 0, bytes(MIB)
    for _ in range(inflated_bytes // MIB):
        crc = zlib.crc32(chunk, crc)
    trailer = crc.to_bytes(4, "little") + (inflated_bytes % 2**32).to_bytes(4, "little")
    return stream + end[:-8] + trailer


def zlib_bomb(inflated_bytes: int) -> bytes:
    """One valid zlib stream of ``inflated_bytes`` zeros (a multiple of 1 MiB)."""
    stream, end = _flushed_deflate(inflated_bytes, zlib.MAX_WBITS)
    adler = (inflated_bytes % 65521) << 16 | 1  # Adler-32 of zeros: a = 1, b = n mod 65521
    return stream + end[:-4] + adler.to_bytes(4, "big")


def multi_member_bomb(inflated_bytes: int, packer=gzip.compress) -> bytes:
    """``inflated_bytes`` zeros as many gzip members (or bzip2 streams) of 16 MiB each."""
    return packer(bytes(16 * MIB)) * (inflated_bytes // (16 * MIB))


def test_the_bomb_builders_make_valid_streams():
    size = 3 * MIB
    assert gzip.decompress(gzip_bomb(size)) == bytes(size)
    assert zlib.decompress(zlib_bomb(size)) == bytes(size)
    assert len(gzip_bomb(64 * MIB)) < 64 * MIB // 500  # it is a bomb
    assert bz2.decompress(multi_member_bomb(32 * MIB, bz2.compress)) == bytes(32 * MIB)


def _nrrd_header(sizes, type_: str, encoding: str, extra: str = "") -> str:
    return (
        f"NRRD0004\ntype: {type_}\ndimension: {len(sizes)}\nsizes: {' '.join(map(str, sizes))}\n"
        f"endian: little\nencoding: {encoding}\n{extra}"
    )


def _attached(folder: Path, sizes, type_: str, encoding: str, body: bytes) -> Path:
    path = folder / "hostile.nrrd"
    path.write_bytes(_nrrd_header(sizes, type_, encoding).encode() + b"\n" + body)
    return path


def _detached(folder: Path, sizes, type_: str, encoding: str, body: bytes) -> Path:
    (folder / "hostile.dat").write_bytes(body)
    path = folder / "hostile.nhdr"
    path.write_text(_nrrd_header(sizes, type_, encoding, "data file: hostile.dat\n"))
    return path


def _mhd(folder: Path, dims: str, packed: bytes, fields: str = "", type_="MET_UCHAR") -> Path:
    (folder / "hostile.zraw").write_bytes(packed)
    path = folder / "hostile.mhd"
    path.write_text(
        f"NDims = 3\nDimSize = {dims}\nElementType = {type_}\nCompressedData = True\n{fields}"
        "ElementDataFile = hostile.zraw\n"
    )
    return path


GIB = 2**30
HUGE = (2000, 2000, 2000)  # 16 GB of uint16
SMALL = (64, 64, 64)  # 256 KiB of uint8
SMALL_OVERFLOW = "inflates to more than the 262,144 bytes the header declares"
EXPANSION = r"inflate to at most|of memory free"
ZARR_OVERFLOW = "chunk decodes to more than the 262,144 bytes of its chunk's voxels"
#: The compressors of the hostile OME-Zarr stores, by NGFF version (zarr v3, zarr v2).
ZARR_CODECS = {"0.5": {"gzip": [GzipCodec()], "blosc": [BloscCodec()]}, "0.4": {"gzip": None}}


def _zarr(folder: Path, ngff: str = "0.5", codec: str = "gzip") -> Path:
    """``hostile.ome.zarr``: one level of SMALL uint8 voxels in one compressed chunk."""
    data = (np.arange(np.prod(SMALL)) % 251).reshape(SMALL).astype(np.uint8)
    compressor = ZARR_CODECS[ngff][codec] if ngff == "0.5" else numcodecs.GZip()
    store = folder / "hostile.ome.zarr"
    return write_ngff(store, data, ngff=ngff, levels=1, chunks=SMALL, compressor=compressor)


def _zarr_chunk(store: Path) -> Path:
    """The one chunk file of :func:`_zarr`'s level."""
    v3 = store / "0" / "c" / "0" / "0" / "0"
    return v3 if v3.exists() else store / "0" / "0.0.0"


def _zarr_with_chunk(folder: Path, ngff: str, packed: bytes) -> Path:
    store = _zarr(folder, ngff)
    _zarr_chunk(store).write_bytes(packed)
    return store


def _zarr_blosc_claiming(folder: Path, declared: int) -> Path:
    """A Blosc chunk whose header declares ``declared`` decoded bytes."""
    store = _zarr(folder, "0.5", "blosc")
    chunk = bytearray(_zarr_chunk(store).read_bytes())
    chunk[4:8] = declared.to_bytes(4, "little")
    _zarr_chunk(store).write_bytes(bytes(chunk))
    return store


def _zarr_of_shape(folder: Path, shape: list[int]) -> Path:
    """A store whose level's metadata claims ``shape`` (uint8), its chunk left as it is."""
    store = _zarr(folder)
    metadata = json.loads((store / "0" / "zarr.json").read_text())
    metadata["shape"] = shape
    (store / "0" / "zarr.json").write_text(json.dumps(metadata))
    return store


#: name -> (builder of the hostile file in a folder, the refusal expected)
HOSTILE = {
    "nrrd-gzip-of-8-bytes-claims-16GB": (
        lambda d: _attached(d, HUGE, "ushort", "gzip", gzip.compress(bytes(8))),
        EXPANSION,
    ),
    "nhdr-gzip-of-8-bytes-claims-16GB": (
        lambda d: _detached(d, HUGE, "ushort", "gzip", gzip.compress(bytes(8))),
        EXPANSION,
    ),
    "nrrd-bzip2-of-8-bytes-claims-16GB": (
        lambda d: _attached(d, HUGE, "ushort", "bzip2", bz2.compress(bytes(8))),
        r"truncated: the header declares|of memory free|not enough memory",
    ),
    "nrrd-gzip-bomb-2GiB-one-member": (
        lambda d: _attached(d, SMALL, "uchar", "gzip", gzip_bomb(2 * GIB)),
        SMALL_OVERFLOW,
    ),
    "nhdr-gzip-bomb-5GiB-many-members": (
        lambda d: _detached(d, SMALL, "uchar", "gzip", multi_member_bomb(5 * GIB)),
        SMALL_OVERFLOW,
    ),
    "nhdr-bzip2-bomb-5GiB-many-streams": (
        lambda d: _detached(d, SMALL, "uchar", "bzip2", multi_member_bomb(5 * GIB, bz2.compress)),
        SMALL_OVERFLOW,
    ),
    "nhdr-gzip-bomb-5GiB-claims-16GB": (
        lambda d: _detached(d, HUGE, "ushort", "gzip", multi_member_bomb(5 * GIB)),
        EXPANSION,
    ),
    "mhd-zlib-bomb-2GiB-claims-a-million-channels": (
        lambda d: _mhd(d, "64 64 64", zlib_bomb(2 * GIB), "ElementNumberOfChannels = 1000000\n"),
        "ElementNumberOfChannels = 1000000: only scalar",
    ),
    "mhd-zlib-of-8-bytes-claims-16GB": (
        lambda d: _mhd(d, "2000 2000 2000", zlib.compress(bytes(8)), type_="MET_USHORT"),
        EXPANSION,
    ),
    "omezarr-0.5-gzip-chunk-bomb-256MiB": (
        lambda d: _zarr_with_chunk(d, "0.5", gzip_bomb(256 * MIB)),
        ZARR_OVERFLOW,
    ),
    "omezarr-0.4-gzip-chunk-of-19-members-304MiB": (
        lambda d: _zarr_with_chunk(d, "0.4", multi_member_bomb(304 * MIB)),
        ZARR_OVERFLOW,
    ),
    "omezarr-blosc-chunk-claims-2GiB": (
        lambda d: _zarr_blosc_claiming(d, 2**31 - 1),
        ZARR_OVERFLOW,
    ),
    "omezarr-level-claims-64GB": (
        lambda d: _zarr_of_shape(d, [4000, 4000, 4000]),
        EXPANSION,
    ),
}


@pytest.mark.parametrize("name", list(HOSTILE))
def test_a_file_that_would_expand_to_gigabytes_is_refused_with_little_memory(tmp_path, name):
    build, problem = HOSTILE[name]
    path = build(tmp_path)
    assert sum(file.stat().st_size for file in tmp_path.iterdir()) < 6 * MIB
    result = _read_in_child(path)
    assert result["outcome"].startswith(f"{tmp_path}/hostile."), result["outcome"]  # a file named
    assert re.search(problem, result["outcome"]), result["outcome"]
    assert result["peak_mib"] < CHILD_PEAK_LIMIT_MIB, result
    assert result["wall_s"] < CHILD_WALL_LIMIT_S, result


# --- NRRD: every encoding, layout, skip ------------------------------------------------------


def _nhdr(path: Path, sizes, data_file: str, *, encoding="raw", type_="short", extra="") -> Path:
    path.write_text(_nrrd_header(sizes, type_, encoding, f"{extra}data file: {data_file}\n"))
    return path


def _nrrd_in_layout(folder: Path, files, data: np.ndarray, encoding: str, layout: str) -> Path:
    """``data`` as an attached NRRD, a detached one, or one file per slice (pattern, LIST)."""
    if layout == "attached":
        return files.nrrd(folder / "a.nrrd", data, encoding=encoding)
    sizes = data.shape[::-1]
    if layout == "detached":
        (folder / "v.dat").write_bytes(files.nrrd_body(data, encoding))
        return _nhdr(folder / "d.nhdr", sizes, "v.dat", encoding=encoding)
    names = [f"s{z}.dat" for z in range(len(data))]
    for name, slab in zip(names, data, strict=True):
        (folder / name).write_bytes(files.nrrd_body(slab, encoding))
    spec = f"s%d.dat 0 {len(data) - 1} 1" if layout == "pattern" else "LIST\n" + "\n".join(names)
    return _nhdr(folder / "p.nhdr", sizes, spec, encoding=encoding)


@pytest.mark.parametrize("encoding", ["raw", "gzip", "bzip2", "ascii"])
@pytest.mark.parametrize("layout", ["attached", "detached", "pattern", "list"])
def test_every_encoding_reads_back_in_every_layout(tmp_path, files, encoding, layout):
    data = files.ramp((4, 3, 5), "i2") - 50
    volume = read_volume(_nrrd_in_layout(tmp_path, files, data, encoding, layout))
    np.testing.assert_array_equal(volume.data, data)
    assert volume.metadata["encoding"] == encoding


@pytest.mark.parametrize("packer", [gzip.compress, bz2.compress], ids=["gzip", "bzip2"])
@pytest.mark.parametrize("attached", [True, False], ids=["attached", "detached"])
def test_several_members_or_streams_read_as_one(tmp_path, files, packer, attached):
    data = files.ramp((6, 5, 4), "u2") * 300
    raw = files.nrrd_body(data)
    body = b"".join(packer(raw[start : start + 37]) for start in range(0, len(raw), 37))
    encoding = "gzip" if packer is gzip.compress else "bzip2"
    build = _attached if attached else _detached
    path = build(tmp_path, data.shape[::-1], "ushort", encoding, body)
    np.testing.assert_array_equal(read_volume(path).data, data)


_PACKERS = {"gzip": gzip.compress, "bzip2": bz2.compress}


@pytest.mark.parametrize(
    ("encoding", "fields", "before", "inflated_before"),
    [
        ("raw", "byte skip: 7\n", b"7 bytes", b""),
        ("raw", "line skip: 2\n", b"line one\r\nline two\n", b""),
        ("raw", "line skip: 1\nbyte skip: 3\n", b"a line\nabc", b""),
        ("raw", "byte skip: -1\n", b"a trailer-less prefix of any length", b""),
        ("raw", "line skip: 1\nbyte skip: -1\n", b"a line\nand junk", b""),
        ("gzip", "byte skip: 10\n", b"", b"0123456789"),  # skipped after inflating
        ("gzip", "line skip: 1\n", b"a line before the gzip data\n", b""),
        ("bzip2", "line skip: 1\nbyte skip: 4\n", b"a line\n", b"abcd"),
        ("ascii", "line skip: 2\n", b"# values\n# one a line\n", b""),
        ("ascii", "byte skip: 5\n", b"12345", b""),
    ],
)
@pytest.mark.parametrize("attached", [True, False], ids=["attached", "detached"])
def test_line_skip_and_byte_skip(
    tmp_path, files, encoding, fields, before, inflated_before, attached
):
    data = files.ramp((4, 3, 5), "i2") - 50
    body = files.nrrd_body(data, encoding)
    if inflated_before:
        body = _PACKERS[encoding](inflated_before + files.nrrd_body(data))
    sizes = data.shape[::-1]
    if attached:
        path = tmp_path / "s.nrrd"
        header = _nrrd_header(sizes, "short", encoding, fields).encode() + b"\n"
        path.write_bytes(header + before + body)
    else:
        (tmp_path / "s.dat").write_bytes(before + body)
        path = _nhdr(tmp_path / "s.nhdr", sizes, "s.dat", encoding=encoding, extra=fields)
    np.testing.assert_array_equal(read_volume(path).data, data)


@pytest.mark.parametrize(
    ("encoding", "fields", "problem"),
    [
        ("gzip", "byte skip: -1\n", r"byte skip: -1 must be 0 or more \(or -1 with raw"),
        ("ascii", "byte skip: -1\n", "or -1 with raw encoding"),
        ("raw", "byte skip: -2\n", "byte skip: -2 must be 0 or more"),
        ("raw", "line skip: -1\n", "line skip: -1 must be 0 or more"),
        ("raw", f"line skip: {10**12}\n", f"line skip: {10**12}: the file ends after 0 of"),
        ("raw", f"byte skip: {10**12}\n", "truncated: 5×3×4 int16 needs 120 bytes"),
        ("gzip", f"byte skip: {10**12}\n", "inflate to at most"),
        ("bzip2", f"byte skip: {10**12}\n", "truncated: the header declares 1,000,000,000,120"),
        ("ascii", f"byte skip: {10**12}\n", "at least 119 bytes, but the file holds only 0"),
        ("hex", "", "encoding 'hex' is not supported"),
        ("zrl", "", "encoding 'zrl' is not supported"),
        ("zip", "", "encoding 'zip' is unknown"),
    ],
)
def test_bad_skips_and_encodings_are_refused_before_reading(
    tmp_path, files, encoding, fields, problem
):
    data = files.ramp((4, 3, 5), "i2") - 50
    known = encoding in ("raw", "gzip", "bzip2", "ascii")
    (tmp_path / "b.dat").write_bytes(files.nrrd_body(data, encoding if known else "raw"))
    path = _nhdr(tmp_path / "b.nhdr", data.shape[::-1], "b.dat", encoding=encoding, extra=fields)
    _refused_cheaply(path, problem)


def _values(count: int, value: str = "7") -> str:
    return " ".join([value] * count)


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("1 2 3", "truncated: 5×3×4 uint8 needs 60 values as text, at least 119 bytes"),
        (
            _values(59) + " " * 10,
            "truncated: 5×3×4 uint8 needs 60 values, but the text holds only 59",
        ),
        (_values(61), "size mismatch: 5×3×4 uint8 needs 60 values, but the text holds more"),
        (_values(60, "300"), "holds 300, which does not fit type uint8"),
        (_values(60, "-1"), "not a number of type uint8|does not fit type uint8"),
        (_values(60, "1.5"), "not a number of type uint8"),
        (_values(60) + " " + "1" * 2000, "a word of more than 1024 bytes"),
    ],
)
def test_ascii_data_must_hold_exactly_the_values_the_header_needs(tmp_path, text, problem):
    (tmp_path / "t.txt").write_text(text)
    path = _nhdr(tmp_path / "t.nhdr", (5, 3, 4), "t.txt", encoding="ascii", type_="uchar")
    _refused_cheaply(path, problem)


def test_ascii_data_claiming_a_huge_grid_is_refused_before_parsing(tmp_path):
    path = tmp_path / "a.nrrd"
    path.write_bytes(_nrrd_header((500, 500, 500), "uchar", "ascii").encode() + b"\n1 2 3\n")
    _refused_cheaply(path, "needs 125,000,000 values as text, at least 249,999,999 bytes")


@pytest.mark.parametrize(("type_", "dtype"), [("int", "i4"), ("uint", "u4"), ("char", "i1")])
def test_ascii_values_at_the_ends_of_their_type_read_back(tmp_path, type_, dtype):
    info = np.iinfo(dtype)
    values = np.array([info.min, 0, info.max, 5] * 6, dtype).reshape(2, 3, 4)
    (tmp_path / "w.txt").write_text("\n".join(map(str, values.ravel())) + "\n")
    name = {"char": "signed char"}.get(type_, type_)
    path = _nhdr(tmp_path / "w.nhdr", (4, 3, 2), "w.txt", encoding="ascii", type_=name)
    np.testing.assert_array_equal(read_volume(path).data, values)


# --- NRRD: how many data files a header may name ---------------------------------------------


def test_a_pattern_naming_a_billion_files_is_refused_before_naming_them(tmp_path):
    path = _nhdr(tmp_path / "p.nhdr", (1, 1, 10**9), "s%d 1 1000000000 1", type_="uchar")
    _refused_cheaply(path, r"gives 1,000,000,000 files; at most|of memory free")


def test_a_pattern_naming_more_files_than_a_list_could_is_refused(tmp_path):
    count = MAX_DATA_FILES + 1
    path = _nhdr(tmp_path / "p.nhdr", (1, 1, count), f"s%d 1 {count} 1", type_="uchar")
    _refused_cheaply(path, f"gives {count:,} files; at most {MAX_DATA_FILES:,} are read")


@pytest.mark.parametrize(
    "pattern", ["s%999999999d", "s%d%d", "s%s", "s%%d%s", "s%(x)d", "s%*d", "plain"]
)
def test_a_pattern_must_have_one_short_integer_format(tmp_path, pattern):
    path = _nhdr(tmp_path / "p.nhdr", (2, 2, 3), f"{pattern} 1 3 1", type_="uchar")
    _refused_cheaply(path, "needs exactly one integer format such as %d")


def test_a_list_longer_than_the_header_limit_is_refused(tmp_path):
    path = _nhdr(tmp_path / "l.nhdr", (1, 1, 600_000), "LIST\n" + "a\n" * 600_000, type_="uchar")
    with pytest.raises(VolumeReadError, match="no end of header"):
        read_volume(path)


# --- MetaImage: compressed data with lying sizes ----------------------------------------------


def test_compressed_data_holding_one_of_the_claimed_channels_reads_with_a_warning(tmp_path, files):
    data = files.ramp((4, 3, 5))
    path = _mhd(tmp_path, "5 3 4", zlib.compress(data.tobytes()), "ElementNumberOfChannels = 4\n")
    with pytest.warns(VolumeReadWarning, match="ElementNumberOfChannels = 4.*one channel"):
        volume = read_volume(path)
    np.testing.assert_array_equal(volume.data, data)


@pytest.mark.parametrize("held", [3, 2])
def test_compressed_data_of_several_channels_is_refused(tmp_path, files, held):
    data = files.ramp((4, 3, 5 * held))
    path = _mhd(tmp_path, "5 3 4", zlib.compress(data.tobytes()), "ElementNumberOfChannels = 3\n")
    _refused_cheaply(path, "ElementNumberOfChannels = 3: only scalar")


@pytest.mark.parametrize(
    ("dims", "fields", "problem"),
    [
        ("5 3 9", "", "truncated: the header declares 135 bytes of data, but the zlib data"),
        ("5 3 2", "", "inflates to more than the 30 bytes the header declares"),
        ("512 512 512", "", "inflate to at most"),
        ("5 3 4", "CompressedDataSize = 100000\n", "CompressedDataSize = 100,000, but the data"),
        ("5 3 4", "CompressedDataSize = -5\n", "CompressedDataSize = -5"),
        ("5 3 4", "CompressedDataSize = 20\n", "truncated: the header declares 60 bytes"),
    ],
)
def test_compressed_data_that_does_not_match_the_header_is_refused(
    tmp_path, files, dims, fields, problem
):
    packed = zlib.compress(files.ramp((4, 3, 5)).tobytes())
    _refused_cheaply(_mhd(tmp_path, dims, packed, fields), problem)


@pytest.mark.parametrize(
    ("fields", "before", "after"),
    [
        ("CompressedDataSize = {size}\n", b"", b""),
        ("CompressedDataSize = {size}\n", b"", b"a trailer that is not read"),
        ("HeaderSize = 16\n", b"x" * 16, b""),
        ("HeaderSize = -1\nCompressedDataSize = {size}\n", b"junk" * 9, b""),
    ],
)
def test_compressed_data_size_and_header_size(tmp_path, files, fields, before, after):
    data = files.ramp((4, 3, 5))
    packed = zlib.compress(data.tobytes())
    path = _mhd(tmp_path, "5 3 4", before + packed + after, fields.format(size=len(packed)))
    np.testing.assert_array_equal(read_volume(path).data, data)


def test_mha_with_local_compressed_data(tmp_path, files):
    data = files.ramp((4, 3, 5), "u2") * 100
    packed = zlib.compress(data.astype("<u2").tobytes())
    header = (
        "NDims = 3\nDimSize = 5 3 4\nElementType = MET_USHORT\nCompressedData = True\n"
        f"CompressedDataSize = {len(packed)}\nElementDataFile = LOCAL\n"
    )
    path = tmp_path / "l.mha"
    path.write_bytes(header.encode() + packed)
    np.testing.assert_array_equal(read_volume(path).data, data)


# --- AVS field: external data with lying sizes ------------------------------------------------


def _fld_header(folder: Path, dims, options: str, data_name: str = "ext.dat") -> Path:
    path = folder / "ext.fld"
    path.write_text(
        f"# AVS field file\nndim=3\ndim1={dims[0]}\ndim2={dims[1]}\ndim3={dims[2]}\nveclen=1\n"
        f"data=byte\nfield=uniform\nvariable 1 file={data_name} {options}\n"
    )
    return path


def _fld_external(folder: Path, dims, options: str, body: bytes) -> Path:
    (folder / "ext.dat").write_bytes(body)
    return _fld_header(folder, dims, options)


@pytest.mark.parametrize(
    ("dims", "options", "problem"),
    [
        ((1000, 1000, 100), "filetype=ascii", "needs 100,000,000 values as text, at least"),
        ((2, 2, 2), f"filetype=ascii offset={10**12}", "needs 1,000,000,000,008 values as text"),
        ((2, 2, 2), f"filetype=ascii stride={10**9}", "needs 7,000,000,001 values as text"),
        ((2, 2, 2), f"filetype=ascii skip={10**12}", f"skip={10**12}: the file ends after 3 of"),
        ((2, 2, 2), f"filetype=binary skip={10**12}", "truncated: 2×2×2 uint8 .* holds only 0"),
        ((2, 2, 2), f"filetype=binary stride={10**9}", "needs 7,000,000,001 bytes of data"),
        ((2, 2, 2), f"filetype=binary offset={10**12}", "truncated: 2×2×2 uint8"),
    ],
)
def test_fld_external_data_that_cannot_hold_the_grid_is_refused_before_reading(
    tmp_path, dims, options, problem
):
    path = _fld_external(tmp_path, dims, options, b"1 2 3\n4 5 6\n7 8 9\n")
    _refused_cheaply(path, problem)


def test_fld_ascii_with_too_few_values_is_refused(tmp_path):
    path = _fld_external(tmp_path, (2, 2, 2), "filetype=ascii", b"1  2  3  4  5  6  7")
    _refused_cheaply(path, "truncated: 2×2×2 uint8 .* needs 8 values, but the text holds only 7")


def test_fld_ascii_offset_and_stride_pick_values(tmp_path, files):
    data = files.ramp((2, 3, 4), "u2")
    pairs = np.stack([np.full(data.size, 9, "u2"), data.ravel()], axis=1).ravel()
    values = " ".join(map(str, [5, 5, 5, *pairs.tolist(), 1, 2]))
    text = f"a title\n{values}\nand words after the values, which are not read\n"
    path = _fld_external(tmp_path, (4, 3, 2), "filetype=ascii skip=1 offset=4 stride=2", b"")
    (tmp_path / "ext.dat").write_text(text)
    np.testing.assert_array_equal(read_volume(path).data, data)


# --- containment: no data file outside the header's folder -----------------------------------

DATA_ZYX = (13, 11, 7)  # 1001 bytes of uint8
KINDS = ["nhdr", "nhdr-list", "nhdr-pattern", "mhd", "fld"]


def _containment_header(folder: Path, kind: str, name: str) -> Path:
    """A header in ``folder`` whose 7×11×13 uint8 data is the file ``name`` (for a pattern:
    ``name`` with its ``1.raw`` as ``%d.raw 1 1 1``)."""
    if kind == "mhd":
        path = folder / "h.mhd"
        path.write_text(
            f"NDims = 3\nDimSize = 7 11 13\nElementType = MET_UCHAR\nElementDataFile = {name}\n"
        )
        return path
    if kind == "fld":
        return _fld_header(folder, (7, 11, 13), "filetype=binary", name)
    spec = {
        "nhdr": name,
        "nhdr-list": f"LIST 3\n{name}",
        "nhdr-pattern": name.replace("1.raw", "%d.raw") + " 1 1 1 3",
    }[kind]
    return _nhdr(folder / "h.nhdr", (7, 11, 13), spec, type_="uchar")


@pytest.fixture
def folders(tmp_path, files):
    """``inside/`` (the headers' folder, with ``sub/`` and links) and valid data outside it."""
    inside = tmp_path / "inside"
    (inside / "sub").mkdir(parents=True)
    data = files.ramp(DATA_ZYX)
    (tmp_path / "outside1.raw").write_bytes(data.tobytes())
    (inside / "sub" / "v1.raw").write_bytes(data.tobytes())
    (inside / "link1.raw").symlink_to(tmp_path / "outside1.raw")
    (inside / "dead1.raw").symlink_to(tmp_path / "missing1.raw")
    (inside / "inner1.raw").symlink_to(inside / "sub" / "v1.raw")
    return tmp_path, inside, data


def _outside_names(root: Path, how: str) -> tuple[str, str]:
    """How a header names the outside file: the name of one that exists, and of one that does
    not, as the same kind of name."""
    return {
        "relative": ("../outside1.raw", "../missing1.raw"),
        "absolute": (str(root / "outside1.raw"), str(root / "missing1.raw")),
        "symlink": ("link1.raw", "dead1.raw"),
        "system": ("/etc/passwd1.raw", "/etc/nothing1.raw"),
    }[how]


def _assert_says_nothing_about_it(exists: VolumeReadError, missing: VolumeReadError, names):
    """The refusal reads the same whether the file exists or not, and gives no size."""
    assert exists.problem.replace(names[0], "NAME") == missing.problem.replace(names[1], "NAME")
    for word in ("1001", "1,001", "exist", "bytes"):
        assert word not in exists.problem


@pytest.mark.parametrize("how", ["relative", "absolute", "symlink", "system"])
@pytest.mark.parametrize("kind", KINDS)
def test_a_data_file_outside_the_folder_is_refused_without_a_word_about_it(folders, kind, how):
    root, inside, _ = folders
    names = _outside_names(root, how)
    refusals = [
        _refused_cheaply(_containment_header(inside, kind, name), "lies outside the header's")
        for name in names
    ]
    _assert_says_nothing_about_it(*refusals, names)


@pytest.mark.parametrize("kind", ["nhdr", "mhd", "fld"])
def test_a_system_file_is_refused_without_a_word_about_it(folders, kind):
    _, inside, _ = folders
    names = ("/etc/passwd", "/etc/no-such-file")
    refusals = [
        _refused_cheaply(_containment_header(inside, kind, name), "outside") for name in names
    ]
    _assert_says_nothing_about_it(*refusals, names)
    if Path(names[0]).is_file():
        assert str(Path(names[0]).stat().st_size) not in refusals[0].problem


@pytest.mark.parametrize("how", ["relative", "absolute", "symlink"])
@pytest.mark.parametrize("kind", KINDS)
def test_an_outside_data_file_reads_when_allowed_for_that_read(folders, kind, how):
    root, inside, data = folders
    header = _containment_header(inside, kind, _outside_names(root, how)[0])
    np.testing.assert_array_equal(read_volume(header, allow_outside_folder=True).data, data)
    _refused_cheaply(header, "lies outside the header's folder")  # allowed for that read only


@pytest.mark.parametrize(
    "name", ["sub/v1.raw", "./sub/../sub/v1.raw", "../inside/sub/v1.raw", "inner1.raw"]
)
@pytest.mark.parametrize("kind", KINDS)
def test_a_data_file_below_the_folder_or_linked_inside_it_reads(folders, kind, name):
    _, inside, data = folders
    np.testing.assert_array_equal(read_volume(_containment_header(inside, kind, name)).data, data)


# --- OME-Zarr: every file zarr reads inside the folder, regular and of a bounded size ---------


def _zarr_edited(edit) -> Callable[[Path], Path]:
    """A builder: :func:`_zarr`'s store in a folder, then ``edit(store, folder)``."""

    def build(folder: Path) -> Path:
        store = _zarr(folder)
        edit(store, folder)
        return store

    return build


def _link_chunk(target: str) -> Callable[[Path, Path], None]:
    def edit(store: Path, folder: Path) -> None:
        chunk = _zarr_chunk(store)
        chunk.unlink()
        chunk.symlink_to(target)

    return edit


def _level_folder_outside(store: Path, folder: Path) -> None:
    (store / "0").rename(folder / "level0")
    (store / "0").symlink_to(folder / "level0")


def _padded_metadata(store: Path, folder: Path) -> None:
    metadata = json.loads((store / "zarr.json").read_text())
    metadata["attributes"]["padding"] = "x" * (2 * MIB)
    (store / "zarr.json").write_text(json.dumps(metadata))


def _fifo_chunk(store: Path, folder: Path) -> None:
    chunk = _zarr_chunk(store)
    chunk.unlink()
    os.mkfifo(chunk)


ZARR_HOSTILE = {
    "chunk-linked-to-dev-zero": (_link_chunk("/dev/zero"), "lies outside the header's folder"),
    "chunk-linked-to-etc-passwd": (
        _link_chunk("/etc/passwd"),
        "lies outside the header's folder",
    ),
    "level-folder-linked-outside": (_level_folder_outside, "lies outside the header's folder"),
    "chunk-a-fifo": (_fifo_chunk, "the zarr file '0/c/0/0/0' is not a regular file"),
    "metadata-of-2MiB": (_padded_metadata, "'zarr.json' holds 2.0 MiB, more than a metadata"),
    "chunk-of-1MiB": (
        lambda store, _: _zarr_chunk(store).write_bytes(bytes(MIB)),
        "holds 1.0 MiB, more than one chunk of the level may",
    ),
}


@pytest.mark.parametrize("name", list(ZARR_HOSTILE))
def test_a_hostile_omezarr_store_is_refused_before_reading_much(tmp_path, name):
    edit, problem = ZARR_HOSTILE[name]
    _refused_cheaply(_zarr_edited(edit)(tmp_path), problem)


def test_a_level_linked_outside_the_store_reads_when_allowed(tmp_path):
    store = _zarr_edited(_level_folder_outside)(tmp_path)
    assert read_volume(store, allow_outside_folder=True).shape_xyz == SMALL
