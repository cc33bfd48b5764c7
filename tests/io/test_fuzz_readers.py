"""Fuzz harness for every reader: mutated volume files, scene documents and PNG chunks give a
result or the reader's own error, within bounded time and memory.

Each example starts from a small valid file (6×5×4 voxels, or a valid scene or PNG), applies a
few mutations (hostile header values, dropped or duplicated fields, overwritten binary fields,
truncation, flipped or appended bytes) and reads it in this process under :func:`budget`, which
measures the time and tracemalloc's peak (it sees NumPy's arrays; both with tracing on, which
slows allocation-heavy code about threefold). ``CI=true`` runs a fixed set of examples;
``VOLVIS_FUZZ_EXAMPLES`` sets how many per case (40 by default)::

    VOLVIS_FUZZ_EXAMPLES=1000 python3 -m pytest tests/io/test_fuzz_readers.py -k nrrd-gzip
"""

from __future__ import annotations

import bz2
import contextlib
import copy
import functools
import gzip
import io
import json
import math
import os
import re
import signal
import struct
import tempfile
import threading
import time
import tracemalloc
import warnings
import zipfile
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numcodecs
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from zarr.codecs import GzipCodec

from volvis.io import VolumeReadError, read_volume
from volvis.io.png import PngError, encode_png, read_png, read_png_scene
from volvis.io.scenes import SceneFileError, parse_scene
from volvis.model import Volume
from volvis.model.scene import RenderBuild, Scene, VolumeReference

CI = os.environ.get("CI", "").lower() == "true"
EXAMPLES = int(os.environ.get("VOLVIS_FUZZ_EXAMPLES", "40"))
MAX_SECONDS = 5.0
MAX_BYTES = 200 * 2**20
#: A read still running after this long is interrupted (and fails) instead of hanging the run.
HANG_SECONDS = 30
#: Address space one read may add; beyond it an allocation is a MemoryError, not a dead machine.
ADDRESS_SPACE_HEADROOM = 4 * 2**30

FUZZ = settings(
    max_examples=EXAMPLES,
    deadline=None,
    derandomize=CI,
    database=None if CI else settings.default.database,
    suppress_health_check=[
        HealthCheck.function_scoped_fixture,
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.large_base_example,
    ],
)


# --- the budget of one read ---------------------------------------------------------------


class Hang(BaseException):
    """A read ran past :data:`HANG_SECONDS` (a BaseException, so that no reader catches it)."""


@dataclass
class Usage:
    """What one read cost."""

    seconds: float = 0.0
    traced_bytes: int = 0

    def excess(self) -> str | None:
        """What went beyond the bounds, in words; None within them."""
        over = []
        if self.seconds > MAX_SECONDS:
            over.append(f"took {self.seconds:.1f} s (bound {MAX_SECONDS:g} s)")
        if self.traced_bytes > MAX_BYTES:
            over.append(f"traced memory peak {self.traced_bytes / 2**20:,.0f} MiB (bound 200 MiB)")
        return "; ".join(over) or None


def _address_space_bytes() -> int:
    """The size of this process's address space (``VmSize`` on Linux)."""
    text = Path("/proc/self/status").read_text()
    return int(re.search(r"^VmSize:\s+(\d+) kB", text, re.MULTILINE)[1]) * 1024


@contextlib.contextmanager
def _address_space_capped() -> Iterator[None]:
    """Cap the address space :data:`ADDRESS_SPACE_HEADROOM` above its size now (Linux)."""
    try:
        import resource

        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        cap = _address_space_bytes() + ADDRESS_SPACE_HEADROOM
    except (ImportError, OSError, TypeError):
        yield
        return
    cap = min([cap, *(v for v in (soft, hard) if v != resource.RLIM_INFINITY)])
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


def _ring(signum: int, frame: Any) -> None:
    raise Hang


@contextlib.contextmanager
def _alarm(seconds: float) -> Iterator[None]:
    """Raise :class:`Hang` after ``seconds`` (where signals allow it)."""
    if (
        not hasattr(signal, "setitimer")
        or threading.current_thread() is not threading.main_thread()
    ):
        yield
        return
    previous = signal.signal(signal.SIGALRM, _ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@contextlib.contextmanager
def budget() -> Iterator[Usage]:
    """Measure the body's time and memory peaks, with guards against a runaway body."""
    usage = Usage()
    with _address_space_capped(), _alarm(HANG_SECONDS), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tracing = tracemalloc.is_tracing()  # e.g. python -X tracemalloc: leave it on
        if tracing:
            tracemalloc.reset_peak()
        else:
            tracemalloc.start()
        traced = tracemalloc.get_traced_memory()[0]
        start = time.perf_counter()
        try:
            yield usage
        finally:
            usage.seconds = time.perf_counter() - start
            usage.traced_bytes = tracemalloc.get_traced_memory()[1] - traced
            if not tracing:
                tracemalloc.stop()


def _undiagnosed(error: BaseException) -> str | None:
    """Whether an accepted error hides a MemoryError, or is read_volume's last resort around
    an exception the reader did not expect (``cannot read it: IndexError: ...``)."""
    cause = error.__cause__
    if isinstance(cause, MemoryError) or (
        cause is not None and not isinstance(cause, OSError) and _raised_by_read_volume(error)
    ):
        return f"the reader did not expect {_described(cause)}"
    return None


def _raised_by_read_volume(error: BaseException) -> bool:
    """Whether read_volume itself raised ``error`` (the readers raise in their own code)."""
    frame = error.__traceback__
    while frame is not None and frame.tb_next is not None:
        frame = frame.tb_next
    return frame is not None and frame.tb_frame.f_code is read_volume.__code__


def _described(error: BaseException) -> str:
    """``module.Type: message`` (``Type: message`` for built-in types), the message shortened."""
    kind = type(error)
    name = (
        kind.__qualname__
        if kind.__module__ == "builtins"
        else f"{kind.__module__}.{kind.__qualname__}"
    )
    return f"{name}: {str(error)[:300]}"


def _judged(accept: Callable[[Any], str | None], result: Any) -> str | None:
    try:
        return accept(result)
    except Exception as exc:
        return f"its result fails the check: {_described(exc)}"


def run_bounded(
    call: Callable[[], Any],
    errors: tuple[type[Exception], ...],
    accept: Callable[[Any], str | None],
) -> str | None:
    """Run ``call`` within the budget; None when it returned what ``accept`` accepts or raised
    one of ``errors`` in time and memory, else what went wrong."""
    with budget() as usage:
        try:
            result = call()
        except errors as exc:
            problem = _undiagnosed(exc)
        except Hang:
            problem = f"still running after {HANG_SECONDS} s"
        except Exception as exc:
            problem = f"raised {_described(exc)}"
        else:
            problem = _judged(accept, result)
    return "; ".join(p for p in (problem, usage.excess()) if p) or None


# --- mutations ------------------------------------------------------------------------------

#: ``key: value``, ``key = value``, ``key=value``, ``key:=value`` lines (NRRD, MetaImage, AVS,
#: ImageJ, the DICOM attribute lines below).
LINE_FIELDS = re.compile(rb"^(?P<key>[^=:#\n]+?)[ \t]*(?::=|:|=)[ \t]*(?P<value>[^\n]*?)\r?$", re.M)
_NUMBER = re.compile(rb"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")
_HOSTILE_NUMBERS = (
    b"1000000000000", b"-1", b"0", b"-7", b"1", b"100000000", b"65536", b"2147483648",
    b"4294967297", b"9223372036854775808", b"18446744073709551617", b"9" * 5000, b"nan", b"NaN",
    b"inf", b"-inf", b"1e999", b"-1e-999", b"6.5", b"0x10", b"+5", b"1e3",
)  # fmt: skip
_HOSTILE_WORDS = (
    b"", b" ", b"x" * 5000, b"\xff\xfe\x80\x00", "é√".encode(), b"../../etc/passwd",
    b"/etc/passwd", b"/dev/zero", b".", b"..", b"%d", b"%s%s%n", b"LIST", b"true", b"False",
    b"None", b"()", b"[]", b"{}", b"\\", b"=", b":", b"#",
)  # fmt: skip
_EXTREME_BYTES = (
    b"\xff", b"\xff\xff", b"\xff" * 4, b"\xff" * 8, b"\x00" * 4, b"\x7f\xff\xff\xff",
    b"\x00\x00\x00\x80", b"\xff\xff\xff\x7f", struct.pack("<f", math.nan),
    struct.pack("<f", math.inf), struct.pack("<d", -math.inf), b"\x00\x00\x80\xbf",
)  # fmt: skip
_EXTREME_FLOATS = (math.nan, math.inf, -math.inf, 0.0, -1.0, 1e30, -1e-30, 3.4e38, 1e-45)
_NUMBERS = st.sampled_from(_HOSTILE_NUMBERS) | st.integers(-9, 10**13).map(lambda n: b"%d" % n)
_JUNK = st.sampled_from(_EXTREME_BYTES) | st.binary(min_size=1, max_size=8)


def _values(words: tuple[bytes, ...]) -> st.SearchStrategy[bytes]:
    """Values to put in a text field: hostile numbers and words, the format's own words."""
    return st.one_of(
        _NUMBERS,
        st.sampled_from(_HOSTILE_WORDS),
        st.sampled_from(words or _HOSTILE_WORDS),
        st.lists(_NUMBERS, max_size=5).map(b" ".join),
        st.binary(max_size=12),
    )


def _packed(fmt: str) -> st.SearchStrategy[bytes]:
    """Extreme and random values of a binary field of ``struct`` format ``fmt``."""
    if fmt.endswith("s"):
        size = struct.calcsize(fmt)
        magics = st.sampled_from([b"n+1\x00", b"ni1\x00", b"n+2\x00", b"\x00" * 4, b"\xff" * 4])
        return st.binary(min_size=size, max_size=size) | magics.map(lambda m: m[:size])
    if fmt[-1] in "fd":
        numbers = st.sampled_from(_EXTREME_FLOATS) | st.floats(width=32 if fmt[-1] == "f" else 64)
    else:
        bits = 8 * struct.calcsize(fmt)
        low, high = (
            (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if fmt[-1].islower() else (0, 2**bits - 1)
        )
        edges = sorted({low, high, 0, 1, max(low, -1), high // 2 + 1, min(high, 65535)})
        numbers = st.sampled_from(edges) | st.integers(low, high)
    return numbers.map(lambda v: struct.pack(fmt, v))


@dataclass(frozen=True)
class Part:
    """One file of a valid sample as the mutations see it.

    ``fields`` finds text fields in ``header`` (groups ``key`` and ``value``) or lists binary
    fields as ``(offset, struct format)``; ``wrap(header, payload)`` makes the file (gzip, zip,
    a TIFF description, a DICOM file), ``header + payload`` when None.
    """

    header: bytes
    payload: bytes = b""
    fields: re.Pattern[bytes] | tuple[tuple[int, str], ...] = LINE_FIELDS
    words: tuple[bytes, ...] = ()
    separator: bytes = b"\n"
    wrap: Callable[[bytes, bytes], bytes] | None = None

    def file(self, header: bytes | None = None, payload: bytes | None = None) -> bytes:
        """The file's bytes, of this part's header and payload unless others are given."""
        header = self.header if header is None else header
        payload = self.payload if payload is None else payload
        return header + payload if self.wrap is None else self.wrap(header, payload)


@st.composite
def _text_mutation(draw: st.DrawFn, header: bytes, part: Part) -> tuple[bytes, str]:
    """Replace a field's value or one number in it, drop the field or add a duplicate."""
    found = list(part.fields.finditer(header))
    if not found:
        return draw(_byte_mutation(header))
    match = draw(st.sampled_from(found))
    start, end = match.span("value")
    value, key = match["value"], match["key"].strip()
    action = draw(st.sampled_from(["value", "number", "drop", "duplicate"]))
    numbers = list(_NUMBER.finditer(value))
    if action == "number" and numbers:
        number = draw(st.sampled_from(numbers))
        value = value[: number.start()] + draw(_NUMBERS) + value[number.end() :]
        return header[:start] + value + header[end:], f"{key!r}: number -> {value[:80]!r}"
    if action == "drop":
        return header[: match.start()] + header[match.end() :], f"drop {key!r}"
    new = draw(_values(part.words))
    if action == "value":
        return header[:start] + new + header[end:], f"{key!r} = {new[:80]!r}"
    repeated = header[match.start() : start] + new + header[end : match.end()]
    at = match.end()
    return header[:at] + part.separator + repeated + header[at:], f"{key!r} again = {new[:80]!r}"


@st.composite
def _binary_mutation(draw: st.DrawFn, header: bytes, part: Part) -> tuple[bytes, str]:
    """Overwrite a binary field with an extreme value, or random header bytes with junk."""
    if part.fields and draw(st.booleans()):
        offset, fmt = draw(st.sampled_from(part.fields))
        value = draw(_packed(fmt))
    else:
        offset = draw(st.integers(0, len(header) - 1))
        value = draw(_JUNK)
    value = value[: len(header) - offset]
    return header[:offset] + value + header[offset + len(value) :], f"@{offset} = {value!r}"


@st.composite
def _byte_mutation(draw: st.DrawFn, data: bytes) -> tuple[bytes, str]:
    """Truncate, flip, overwrite or append bytes anywhere in a file."""
    action = draw(
        st.sampled_from(["truncate", "flip", "overwrite", "append"]) if data else st.just("append")
    )
    if action == "append":
        tail = draw(st.binary(min_size=1, max_size=64) | st.sampled_from([b"\x00" * 4096, data]))
        return data + tail, f"append {len(tail)} bytes {tail[:16]!r}"
    at = draw(st.integers(0, len(data) - 1))
    if action == "truncate":
        return data[:at], f"truncate to {at} of {len(data)} bytes"
    if action == "flip":
        mask = draw(st.integers(1, 255))
        return data[:at] + bytes([data[at] ^ mask]) + data[at + 1 :], f"flip @{at} ^ {mask:#x}"
    value = draw(_JUNK)
    return data[:at] + value + data[at + len(value) :], f"overwrite @{at} = {value!r}"


def _header_mutation(header: bytes, part: Part) -> st.SearchStrategy[tuple[bytes, str]]:
    if not header:
        return _byte_mutation(header)
    return (
        _binary_mutation(header, part)
        if isinstance(part.fields, tuple)
        else _text_mutation(header, part)
    )


@dataclass(frozen=True)
class Sample:
    """Mutated files (name -> bytes), the options to read them with, and what was done."""

    files: dict[str, bytes] = field(repr=False)
    options: dict[str, Any]
    steps: tuple[str, ...]


@st.composite
def mutated(draw: st.DrawFn, parts: dict[str, Part], options: st.SearchStrategy) -> Sample:
    """One file of ``parts`` mutated: header mutations, a shorter payload, then file bytes."""
    name = draw(st.sampled_from(sorted(parts)))
    part = parts[name]
    header, payload, steps = part.header, part.payload, [name]
    for _ in range(draw(st.integers(0, 3))):
        header, step = draw(_header_mutation(header, part))
        steps.append(step)
    if payload and draw(st.integers(0, 4)) == 0:
        payload = payload[: draw(st.integers(0, len(payload) - 1))]
        steps.append(f"payload cut to {len(payload)} bytes")
    data = part.file(header, payload)
    for _ in range(draw(st.integers(0, 2))):
        data, step = draw(_byte_mutation(data))
        steps.append(step)
    files = {n: data if n == name else p.file() for n, p in parts.items()}
    return Sample(files, draw(options), tuple(steps))


# --- valid volume files -----------------------------------------------------------------------

_VOXELS = (np.arange(120) % 200).reshape(4, 5, 6).astype("<i2")  # [z, y, x]: 6×5×4
_RAW = _VOXELS.tobytes()
_FORMAT_WORDS = (
    b"raw", b"gzip", b"gz", b"bzip2", b"bz2", b"ascii", b"text", b"hex", b"double", b"float",
    b"int64", b"uint64", b"int8", b"uchar", b"block", b"little", b"big", b"LOCAL", b"True",
    b"False", b"MET_DOUBLE", b"MET_UCHAR", b"MET_LONG_LONG", b"MET_FLOAT_ARRAY", b"MET_OTHER",
    b"byte", b"xdr_float", b"xdr_double", b"integer", b"uniform", b"rectilinear", b"irregular",
    b"Image", b"left-posterior-superior", b"right-anterior-superior", b"3D-right-handed",
    b"(1,0,0) (0,1,0) (0,0,2)", b"(nan,0,0) (0,0,0) none", b"(0,0,0) (0,0,0) (0,0,0)", b"none",
    b"v.raw", b"v.%d 1 4 1", b"v.%03d 0 3 1 2", b"LIST 2", b"v.raw v.raw", b"filetype=ascii",
    b"skip=100000", b"stride=0", b"1 1 1", b"-1 -1 -1", b"0 0 0", b"nan nan nan",
)  # fmt: skip


def _gzipped(header: bytes, payload: bytes) -> bytes:
    return gzip.compress(header + payload, mtime=0)


_NRRD_ENCODINGS = {
    "raw": bytes,
    "gzip": lambda data: gzip.compress(data, mtime=0),
    "bzip2": bz2.compress,
    "ascii": lambda data: " ".join(map(str, np.frombuffer(data, "<i2"))).encode() + b"\n",
}


def _nrrd(encoding: str) -> dict[str, Part]:
    header = _nrrd_header(f"encoding: {encoding}\n\n".encode())
    return {"v.nrrd": Part(header, _NRRD_ENCODINGS[encoding](_RAW), words=_FORMAT_WORDS)}


def _nrrd_header(tail: bytes) -> bytes:
    return (
        b"NRRD0004\n# a comment\ntype: short\ndimension: 3\nspace: left-posterior-superior\n"
        b"sizes: 6 5 4\nspace directions: (1,0,0) (0,1,0) (0,0,2)\nspace origin: (-3,0,5)\n"
        b'space units: "mm" "mm" "mm"\nkinds: domain domain domain\nendian: little\n'
        b"byte skip: 0\nvolvis:=fuzz\n" + tail
    )


def _nhdr() -> dict[str, Part]:
    header = _nrrd_header(b"encoding: raw\ndata file: v.raw\n")
    return {"v.nhdr": Part(header, words=_FORMAT_WORDS), "v.raw": Part(b"", _RAW)}


def _metaimage(suffix: str, compressed: bool) -> dict[str, Part]:
    payload = zlib.compress(_RAW) if compressed else _RAW
    header = (
        b"ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
        b"TransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = -3 0 5\nElementSpacing = 1 1 2\n"
        b"DimSize = 6 5 4\nElementNumberOfChannels = 1\nElementType = MET_SHORT\n"
        + (f"CompressedData = True\nCompressedDataSize = {len(payload)}\n" if compressed else
           "CompressedData = False\nHeaderSize = 0\n").encode()
    )  # fmt: skip
    if suffix == ".mha":
        return {"v.mha": Part(header + b"ElementDataFile = LOCAL\n", payload, words=_FORMAT_WORDS)}
    data_name = "v.zraw" if compressed else "v.raw"
    header += f"ElementDataFile = {data_name}\n".encode()
    return {"v.mhd": Part(header, words=_FORMAT_WORDS), data_name: Part(b"", payload)}


#: NIfTI-1 header fields: sizeof_hdr, dim[8], intent, datatype, bitpix, pixdim[8], vox_offset,
#: scl_slope/inter, qform/sform codes, quaternion and offsets, srow_x/y/z, magic.
_NIFTI_FIELDS = (
    (0, "<i"), *((40 + 2 * i, "<h") for i in range(8)), (68, "<h"), (70, "<h"), (72, "<h"),
    *((76 + 4 * i, "<f") for i in range(8)), (108, "<f"), (112, "<f"), (116, "<f"),
    (252, "<h"), (254, "<h"), *((256 + 4 * i, "<f") for i in range(18)), (344, "4s"),
)  # fmt: skip


def _nifti(gz: bool) -> dict[str, Part]:
    import nibabel

    image = nibabel.Nifti1Image(np.ascontiguousarray(_VOXELS.T), np.diag([1.0, 1.0, 2.0, 1.0]))
    image.header.set_xyzt_units("mm")
    image.set_qform(image.affine, code=1)
    raw = bytearray(image.to_bytes())
    struct.pack_into("<ff", raw, 112, 2.0, -5.0)  # scl_slope, scl_inter
    name = "v.nii.gz" if gz else "v.nii"
    wrap = _gzipped if gz else None
    return {name: Part(bytes(raw[:352]), bytes(raw[352:]), _NIFTI_FIELDS, wrap=wrap)}


_NPY_FIELDS = re.compile(rb"'(?P<key>\w+)':\s*(?P<value>'[^']*'|\([^)]*\)|\w+)")
_NPY_WORDS = (
    b"(4, 5, 1000000000000)", b"(-1, 5, 6)", b"()", b"(0, 5, 6)", b"(4, 5, 6, 1)", b"(120,)",
    b"(2**64, 1, 1)", b"'|O'", b"'<U4'", b"'>f8'", b"'V3'", b"'|b1'", b"'<c8'", b"'<M8[s]'",
    b"[('a', '<i2')]", b"True", b"'<i2'",
)  # fmt: skip


def _npy_file(header: bytes, payload: bytes) -> bytes:
    """A version 1.0 ``.npy`` file: magic, header length, the header dict, the data."""
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header + payload


def _npz_file(compression: int) -> Callable[[bytes, bytes], bytes]:
    def wrap(header: bytes, payload: bytes) -> bytes:
        buffer = io.BytesIO()
        with zipfile.ZipFile(buffer, "w", compression) as archive:
            archive.writestr(zipfile.ZipInfo("volume.npy"), _npy_file(header, payload), compression)
        return buffer.getvalue()

    return wrap


def _numpy(suffix: str, compression: int = zipfile.ZIP_STORED) -> dict[str, Part]:
    buffer = io.BytesIO()
    np.save(buffer, _VOXELS)
    raw = buffer.getvalue()
    start = 10 if raw[6] == 1 else 12  # magic, version and header length
    end = raw.index(b"\n", start) + 1
    wrap = _npy_file if suffix == ".npy" else _npz_file(compression)
    part = Part(raw[start:end], raw[end:], _NPY_FIELDS, _NPY_WORDS, b", ", wrap)
    return {f"v{suffix}": part}


def _tiff_bytes(**kwargs: Any) -> bytes:
    import tifffile

    buffer = io.BytesIO()
    tifffile.imwrite(buffer, _VOXELS, **kwargs)
    return buffer.getvalue()


def _tiff_fields(data: bytes) -> tuple[tuple[int, str], ...]:
    """Every IFD entry's type, count and value/offset, each IFD's entry count, the first IFD."""
    import tifffile

    fields = [(4, "<I")]
    with tifffile.TiffFile(io.BytesIO(data)) as tif:
        for page in tif.pages:
            fields.append((page.offset, "<H"))
            for tag in page.tags.values():
                fields += [(tag.offset + 2, "<H"), (tag.offset + 4, "<I"), (tag.offset + 8, "<I")]
    return tuple(fields)


def _tiff() -> dict[str, Part]:
    data = _tiff_bytes(photometric="minisblack")
    return {"v.tif": Part(data, fields=_tiff_fields(data))}


@functools.cache
def _description_entry() -> int:
    """Where the ImageJ TIFF's ImageDescription entry is."""
    import tifffile

    with tifffile.TiffFile(io.BytesIO(_imagej_tiff())) as tif:
        return tif.pages[0].tags["ImageDescription"].offset


def _with_description(header: bytes, payload: bytes) -> bytes:
    """The TIFF ``payload`` with its first ImageDescription replaced by ``header`` (appended,
    the tag's count and offset patched)."""
    entry = _description_entry()
    out = bytearray(payload + b"\x00" * (len(payload) % 2))
    if len(out) < entry + 12:
        return payload
    struct.pack_into("<II", out, entry + 4, len(header) + 1, len(out))
    return bytes(out + header + b"\x00")


@functools.cache
def _imagej_tiff() -> bytes:
    metadata = {"spacing": 2.0, "unit": "micron", "axes": "ZYX"}
    return _tiff_bytes(imagej=True, metadata=metadata, resolution=(2.0, 4.0))


def _tiff_imagej() -> dict[str, Part]:
    import tifffile

    with tifffile.TiffFile(io.BytesIO(_imagej_tiff())) as tif:
        description = tif.pages[0].tags["ImageDescription"].value.encode()
    return {"v.tif": Part(description, _imagej_tiff(), wrap=_with_description)}


_DICOM_BINARY_VRS = {"US": "<H", "SS": "<h", "UL": "<I", "SL": "<i", "FL": "<f", "FD": "<d"}
_DICOM_LONG_VRS = {"OB", "OW", "OF", "OD", "OL", "OV", "SQ", "UT", "UN", "UC", "UR"}
_DICOM_WORDS = (
    b"1.2.840.10008.1.2", b"1.2.840.10008.1.2.2", b"1.2.840.10008.1.2.4.50",
    b"1.2.840.10008.1.2.1.99", b"1.2.840.10008.1.2.5", b"RGB", b"PALETTE COLOR", b"MONOCHROME1",
    b"YBR_FULL", b"3", b"65535", b"4294967295", b"1\\0\\0\\0\\0\\0", b"0\\0\\0\\0\\0\\0",
    b"nan\\nan", b"1e999\\-1e999\\0", b"-0.5\\0.5",
)  # fmt: skip


def _dicom_value(vr: str, text: bytes) -> bytes:
    """A value as DICOM stores it; text a binary VR cannot hold is written as it is."""
    fmt = _DICOM_BINARY_VRS.get(vr)
    if fmt is not None:
        convert = float if fmt[-1] in "fd" else int
        with contextlib.suppress(ValueError, OverflowError, struct.error):
            return b"".join(struct.pack(fmt, convert(v)) for v in text.split(b"\\"))
        return text
    return text + (b"\x00" if vr == "UI" else b" ") * (len(text) % 2)


def _dicom_element(tag: int, vr: str, value: bytes) -> bytes:
    head = struct.pack("<HH", tag >> 16, tag & 0xFFFF) + vr.encode()
    if vr in _DICOM_LONG_VRS:
        return head + b"\x00\x00" + struct.pack("<I", len(value)) + value
    value = value[:0xFFFE]
    return head + struct.pack("<H", len(value)) + value


def _dicom_file(header: bytes, payload: bytes) -> bytes:
    """An explicit-VR little-endian DICOM file of ``Keyword=value`` lines and pixel data."""
    from pydicom.datadict import dictionary_VR, tag_for_keyword

    elements = []
    for line in header.splitlines():
        keyword, _, value = line.partition(b"=")
        tag = tag_for_keyword(keyword.decode("latin-1").strip())
        if tag is not None:  # a mutation may have broken the keyword
            vr = dictionary_VR(tag)
            elements.append((tag, _dicom_element(tag, vr, _dicom_value(vr, value))))
    elements.sort(key=lambda element: element[0])
    meta = b"".join(data for tag, data in elements if tag >> 16 == 2)
    body = b"".join(data for tag, data in elements if tag >> 16 != 2)
    length = _dicom_element(0x00020000, "UL", struct.pack("<I", len(meta)))
    return bytes(128) + b"DICM" + length + meta + body + _dicom_element(0x7FE00010, "OW", payload)


def _dicom_lines(instance: int, extra: str) -> bytes:
    ct = "1.2.840.10008.5.1.4.1.1.2"
    return (
        f"MediaStorageSOPClassUID={ct}\nMediaStorageSOPInstanceUID=1.2.3.4.{instance}\n"
        f"TransferSyntaxUID=1.2.840.10008.1.2.1\nSOPClassUID={ct}\n"
        f"SOPInstanceUID=1.2.3.4.{instance}\nModality=CT\nSeriesInstanceUID=1.2.3.4.5\n"
        "ImageOrientationPatient=1\\0\\0\\0\\1\\0\nSliceThickness=2\nSamplesPerPixel=1\n"
        "PhotometricInterpretation=MONOCHROME2\nRows=5\nColumns=6\nPixelSpacing=0.75\\0.5\n"
        "BitsAllocated=16\nBitsStored=12\nHighBit=11\nPixelRepresentation=0\n"
        f"RescaleIntercept=-1000\nRescaleSlope=1\n{extra}"
    ).encode()


def _dicom_series() -> dict[str, Part]:
    pixels = _VOXELS.astype("<u2")
    return {
        f"series/slice{z}.dcm": Part(
            _dicom_lines(
                z, f"InstanceNumber={z + 1}\nImagePositionPatient=-10\\20\\{100 + 2 * z}\n"
            ),
            pixels[z].tobytes(),
            words=_DICOM_WORDS,
            wrap=_dicom_file,
        )
        for z in range(pixels.shape[0])
    }


def _dicom_multiframe() -> dict[str, Part]:
    header = _dicom_lines(0, "NumberOfFrames=4\n")
    pixels = _VOXELS.astype("<u2").tobytes()
    return {"frames.dcm": Part(header, pixels, words=_DICOM_WORDS, wrap=_dicom_file)}


_FLD_HEADER = (
    b"# AVS field file\nndim=3\ndim1=6\ndim2=5\ndim3=4\nnspace=3\nveclen=1\ndata=short\n"
    b"field=uniform\nmin_ext=-3 0 5\nmax_ext=2 4 11\n"
)


def _fld() -> dict[str, Part]:
    return {"v.fld": Part(_FLD_HEADER + b"\x0c\x0c", _RAW, words=_FORMAT_WORDS)}


def _fld_external() -> dict[str, Part]:
    header = _FLD_HEADER + b"variable 1 file=vox.bin filetype=binary skip=4\n"
    return {"v.fld": Part(header, words=_FORMAT_WORDS), "vox.bin": Part(b"", b"HDR!" + _RAW)}


def _tuwien() -> dict[str, Part]:
    fields = ((0, "<H"), (2, "<H"), (4, "<H"))
    return {"v.dat": Part(struct.pack("<3H", 6, 5, 4), _VOXELS.astype("<u2").tobytes(), fields)}


_INTS = (6, 5, 4, 0, -1, 1, 10**8, 10**12, 2**31, 2**32 + 6, 2**63, 2**64 + 6)
_TRIPLES = st.sampled_from([
    (1, 1, 2), (0, 1, 1), (-1, 1, 1), (math.nan, 1, 1), (math.inf, 1, 1), (1e308, 1e308, 1e308),
    (1, 1), (1, 1, 1, 1), "1,1,2", "1x1", "a,b,c", "", 5, [], None, (True, 1, 1), ("1", 1, 1),
])  # fmt: skip
_SPACING = st.fixed_dictionaries({}, optional={"spacing": _TRIPLES})
_SHAPES = st.tuples(*[st.sampled_from(_INTS)] * 3) | st.sampled_from(
    ["6x5x4", "6,5", "6 5 4 1", "", "axbxc", (6, 5), (6, 5, 4, 1), (6.0, 5.5, 4), None, 6]
)
_DTYPES = st.sampled_from(
    ["<i2", ">i2", "uint8", "float64", "float16", "bool", "complex64", "object", "U4", "V2",
     "S3", "datetime64[s]", "nonsense", "", 7, None, [("a", "<i2")]]
)  # fmt: skip
_RAW_OPTIONS = st.fixed_dictionaries(
    {"shape": st.just((6, 5, 4)) | _SHAPES, "dtype": st.just("int16") | _DTYPES},
    optional={
        "offset": st.sampled_from([0, 2, -1, 10**12, 2**63, "8", "x", 1.5, math.nan, None]),
        "byte_order": st.sampled_from(["little", "big", "native", "middle", "", None, 0]),
        "spacing": _TRIPLES,
    },
)


_NO_OPTIONS = st.just({})
_NIFTI_OPTIONS = st.fixed_dictionaries(
    {}, optional={"index": st.sampled_from([0, 1, -1, 10**12, "0", 1.5, None])}
)


@dataclass(frozen=True)
class Case:
    """A format as fuzzed: its valid files, the path read (relative to their folder), the
    options of the valid read and a strategy of options for the mutated ones."""

    name: str
    build: Callable[[], dict[str, Part]]
    target: str
    options: st.SearchStrategy[dict[str, Any]] = _NO_OPTIONS
    valid_options: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        return self.name


def _raw() -> dict[str, Part]:
    return {"vol.raw": Part(b"", _RAW)}


_ZARR_METADATA = frozenset({"zarr.json", ".zarray", ".zattrs", ".zgroup"})
_ZARR_WORDS = (
    b'"0"', b'"1"', b'"../0"', b'"/etc"', b'"0/.."', b'"."', b'"space"', b'"time"', b'"channel"',
    b'"x"', b'"q"', b'"millimeter"', b'"parsec"', b'"scale"', b'"translation"', b'"0.4"',
    b'"0.5"', b'"gzip"', b'"zstd"', b'"blosc"', b'"bytes"', b'"uint8"', b'"float64"',
    b'"string"', b'"<f8"', b'"|O"', b"[1, 1]", b"[0, 0, 0]", b"[-1, 1, 1]", b"[1e308, 1, 1]",
    b"[4000000, 4000000, 4000000]", b"[64, 64, 64]", b"[0, 5, 6]", b"null", b"[]", b"{}",
    b'{"id": "zlib"}', b'[{"name": "bytes"}]', b'{"name": "regular"}',
)  # fmt: skip
_ZARR_OPTIONS = st.fixed_dictionaries(
    {},
    optional={
        "level": st.sampled_from([0, 1, 2, -1, "1", "auto", None, True, 10**12]),
        "time": st.sampled_from([0, 1, -1, "0"]),
        "channel": st.sampled_from([0, 1, 1.5]),
    },
)


def _json_lines(document: Any) -> bytes:
    """JSON with one key a line and each list of plain values on one line, so that
    :data:`LINE_FIELDS` finds every value."""
    text = json.dumps(document, indent=1)
    return re.sub(
        r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: f"[{' '.join(m[1].split())}]", text
    ).encode()


def _omezarr(ngff: str) -> dict[str, Part]:
    """A two-level OME-Zarr image (gzip chunks) with a scale and a translation: its metadata
    files as lines of JSON, its chunks as payloads."""
    from tests.io.ngff_stores import write_ngff

    with tempfile.TemporaryDirectory() as folder:
        store = write_ngff(
            Path(folder) / "v.ome.zarr",
            _VOXELS,
            ngff=ngff,
            levels=2,
            scale=(2.0, 1.0, 1.0),
            translation=(5.0, 0.0, -3.0),
            unit="millimeter",
            chunks=(2, 5, 6),
            compressor=[GzipCodec()] if ngff == "0.5" else numcodecs.GZip(),
        )
        files = sorted(file for file in store.rglob("*") if file.is_file())
        return {
            f"v.ome.zarr/{file.relative_to(store)}": (
                Part(_json_lines(json.loads(file.read_bytes())), words=_ZARR_WORDS)
                if file.name in _ZARR_METADATA
                else Part(b"", file.read_bytes())
            )
            for file in files
        }


CASES = (
    *(Case(f"nrrd-{e}", functools.partial(_nrrd, e), "v.nrrd") for e in _NRRD_ENCODINGS),
    Case("nhdr", _nhdr, "v.nhdr"),
    Case("mha-raw", functools.partial(_metaimage, ".mha", False), "v.mha"),
    Case("mha-zlib", functools.partial(_metaimage, ".mha", True), "v.mha"),
    Case("mhd-raw", functools.partial(_metaimage, ".mhd", False), "v.mhd"),
    Case("mhd-zlib", functools.partial(_metaimage, ".mhd", True), "v.mhd"),
    Case("nii", functools.partial(_nifti, False), "v.nii", _NIFTI_OPTIONS),
    Case("nii.gz", functools.partial(_nifti, True), "v.nii.gz"),
    Case("npy", functools.partial(_numpy, ".npy"), "v.npy", _SPACING),
    Case("npz", functools.partial(_numpy, ".npz"), "v.npz", _SPACING),
    Case("npz-deflated", functools.partial(_numpy, ".npz", zipfile.ZIP_DEFLATED), "v.npz"),
    Case("tiff", _tiff, "v.tif", _SPACING),
    Case("tiff-imagej", _tiff_imagej, "v.tif"),
    Case("dicom-series", _dicom_series, "series"),
    Case("dicom-multiframe", _dicom_multiframe, "frames.dcm"),
    Case("fld", _fld, "v.fld"),
    Case("fld-external", _fld_external, "v.fld"),
    Case("raw", _raw, "vol.raw", _RAW_OPTIONS, {"shape": (6, 5, 4), "dtype": "int16"}),
    Case("tuwien", _tuwien, "v.dat", _SPACING),
    Case("omezarr-0.4", functools.partial(_omezarr, "0.4"), "v.ome.zarr", _ZARR_OPTIONS),
    Case("omezarr-0.5", functools.partial(_omezarr, "0.5"), "v.ome.zarr", _ZARR_OPTIONS),
)


@functools.cache
def valid_parts(name: str) -> dict[str, Part]:
    """The valid files of the case called ``name``, built once."""
    return next(case for case in CASES if case.name == name).build()


def write_files(folder: Path, files: dict[str, bytes]) -> None:
    for name, data in files.items():
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(data)


def _is_volume(result: Any) -> str | None:
    return None if isinstance(result, Volume) else f"returned {type(result).__name__}"


def volume_problem(case: Case, sample: Sample) -> str | None:
    """What is wrong with reading the sample's files, None when nothing is."""
    with tempfile.TemporaryDirectory() as folder:
        write_files(Path(folder), sample.files)
        path = Path(folder) / case.target
        return run_bounded(
            lambda: read_volume(path, **sample.options), (VolumeReadError,), _is_volume
        )


@pytest.mark.parametrize("case", CASES, ids=repr)
def test_the_unmutated_files_read(case):
    parts = valid_parts(case.name)
    with tempfile.TemporaryDirectory() as folder:
        write_files(Path(folder), {name: part.file() for name, part in parts.items()})
        volume = read_volume(Path(folder) / case.target, **case.valid_options)
    assert volume.shape_xyz == (6, 5, 4)


@pytest.mark.parametrize("case", CASES, ids=repr)
@FUZZ
@given(data=st.data())
def test_mutated_files_give_a_volume_or_a_volume_read_error(case, data):
    sample = data.draw(mutated(valid_parts(case.name), case.options), label="sample")
    problem = volume_problem(case, sample)
    assert problem is None, f"{case.name}: {problem}\n{sample}"


def _overwrite(at: int, value: bytes) -> Callable[[bytes], bytes]:
    return lambda data: data[:at] + value + data[at + len(value) :]


def _flip(at: int, mask: int) -> Callable[[bytes], bytes]:
    return lambda data: data[:at] + bytes([data[at] ^ mask]) + data[at + 1 :]


def _cut(size: int) -> Callable[[bytes], bytes]:
    return lambda data: data[:size]


def _replace(*pairs: bytes) -> Callable[[bytes], bytes]:
    """Replace ``pairs[0]`` by ``pairs[1]``, ``pairs[2]`` by ``pairs[3]`` and so on."""
    return lambda data: functools.reduce(
        lambda text, pair: text.replace(*pair), zip(pairs[::2], pairs[1::2], strict=True), data
    )


#: Failures the tests above found, minimised: case, file, edit of its header (before any
#: wrapping), edit of the file's bytes.
KNOWN_HOSTILE = {
    "nii-xyzt-units-255": ("nii", "v.nii", _overwrite(123, b"\xff"), None),
    "nii.gz-header-116-to-123-ff": ("nii.gz", "v.nii.gz", _overwrite(116, b"\xff" * 8), None),
    "nii-vox-offset-minus-inf": ("nii", "v.nii", _overwrite(108, b"\x00\x00\x80\xff"), None),
    "npy-descr-empty-tuple": ("npy", "v.npy", _replace(b"'<i2'", b"()"), None),
    "npz-deflated-bit-40-flipped": ("npz-deflated", "v.npz", None, _flip(40, 0x02)),
    "tiff-ifd-count-flipped": ("tiff", "v.tif", None, _flip(10, 0x01)),
    "tiff-imagej-cut-to-2-bytes": ("tiff-imagej", "v.tif", None, _cut(2)),
    "dicom-samples-per-pixel-10e12": (
        "dicom-series",
        "series/slice0.dcm",
        _replace(b"SamplesPerPixel=1", b"SamplesPerPixel=1000000000000"),
        None,
    ),
    "dicom-position-of-one-number": (
        "dicom-series",
        "series/slice0.dcm",
        _replace(b"ImagePositionPatient=-10\\20\\100", b"ImagePositionPatient=157"),
        None,
    ),
    "dicom-two-samples-per-pixel-values": (
        "dicom-series",
        "series/slice0.dcm",
        _replace(b"SamplesPerPixel=1", b"SamplesPerPixel=1\\1"),
        None,
    ),
    "dicom-multiframe-bits-stored-1420": (
        "dicom-multiframe",
        "frames.dcm",
        _replace(b"BitsStored=12", b"BitsStored=1420"),
        None,
    ),
    "dicom-multiframe-deflated-syntax-of-plain-data": (
        "dicom-multiframe",
        "frames.dcm",
        _replace(b"1.2.840.10008.1.2.1\n", b"1.2.840.10008.1.2.1.99\n"),
        None,
    ),
    "dicom-cut-in-an-element-header": ("dicom-series", "series/slice0.dcm", None, _cut(501)),
    "dicom-multiframe-cut-in-an-element-header": (
        "dicom-multiframe",
        "frames.dcm",
        None,
        _cut(483),
    ),
    "dicom-element-length-from-a-damaged-tag": (
        "dicom-series",
        "series/slice2.dcm",
        _replace(
            b"1.2.840.10008.1.2.1\n",
            b"1.2.840.10008.1.2.1096\n",
            b"Columns=6\n",
            b"Columns=6\nColumns=~<\x85\xae#Y\xda\x1c\xff\xfe\x08\xde\n",
        ),
        _overwrite(199, b"{\xa8\xa5\xf3Y\xa1o\xe1"),
    ),
}


@pytest.mark.parametrize("known", KNOWN_HOSTILE)
def test_known_hostile_files_give_a_volume_or_a_volume_read_error(known):
    name, file, header_edit, file_edit = KNOWN_HOSTILE[known]
    case, parts = next(c for c in CASES if c.name == name), valid_parts(name)
    part = parts[file]
    data = part.file(header_edit(part.header) if header_edit else None)
    files = {n: p.file() for n, p in parts.items()} | {file: file_edit(data) if file_edit else data}
    assert volume_problem(case, Sample(files, {}, (known,))) is None


# --- scenes ------------------------------------------------------------------------------------

SCENES = Path(__file__).resolve().parents[1] / "data" / "scenes"
_JSON_FRAGMENTS = (
    "NaN", "Infinity", "-Infinity", "1e999", "-1e999", "1" + "0" * 30, "-" + "9" * 30,
    str(2**63), "-1", "0", "1e-320", "true", "false", "null", '""', '"' + "x" * 10_000 + '"',
    '"\\u0000\\ud800"', "[]", "{}", "[[[]]]", "[" * 5000 + "]" * 5000,
    '{"a":' * 2000 + "1" + "}" * 2000, "[" + ",".join(["0.5"] * 20_000) + "]", '"mip"',
    '"../../etc/passwd"', "0.5", "[0.5, 0.5, 0.5]", "[1, 0, 0, 0]",
    '{"value": 0, "r": 0, "g": 0, "b": 0, "a": 0}',
)  # fmt: skip
_JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=6,
)


@functools.cache
def scene_documents() -> dict[str, Any]:
    """Valid scene documents: the current schema (every field set) and the example files."""
    scene = Scene(
        volume=VolumeReference(
            path="head.nrrd", sha256="ab" * 32, options={"shape": [6, 5, 4], "dtype": "int16"}
        ),
        build=RenderBuild(volvis="1", sources="abc", numba="0.60", llvmlite="0.43", cpu="x86"),
    )
    documents = {"current": json.loads(scene.to_json())}
    for version in (0, 1):
        documents[f"schema-v{version}"] = json.loads(
            (SCENES / f"schema-v{version}.json").read_text()
        )
    return documents


def _children(node: Any) -> list[tuple[Any, Any]]:
    if isinstance(node, dict):
        return list(node.items())
    return list(enumerate(node)) if isinstance(node, list) else []


def _json_paths(node: Any, prefix: tuple = ()) -> Iterator[tuple]:
    yield prefix
    for key, child in _children(node):
        yield from _json_paths(child, (*prefix, key))


def _at(document: Any, path: tuple) -> Any:
    for key in path:
        document = document[key]
    return document


def _grown(element: Any, count: int = 20_000) -> str:
    """A JSON list of ``count`` copies of ``element``."""
    return "[" + ",".join([json.dumps(element)] * count) + "]"


def _fragments(document: Any) -> st.SearchStrategy[str]:
    """JSON text to put in a scene: hostile values, random values, parts of the document."""
    parts = st.sampled_from(list(_json_paths(document))).map(lambda p: json.dumps(_at(document, p)))
    return st.sampled_from(_JSON_FRAGMENTS) | _JSON_VALUES.map(json.dumps) | parts


@st.composite
def _scene_edit(
    draw: st.DrawFn, holder: list, document: Any, sentinel: str
) -> tuple[str | None, str]:
    """Edit ``holder[0]`` at a random path below the root: drop a key, or put ``sentinel`` in
    place of a value, as a new key or for a grown list. Returns the JSON text ``sentinel``
    stands for (None when there is none) and what was done."""
    paths = list(_json_paths(holder[0]))[1:]  # not the root
    if not paths:
        return None, "nothing left to edit"
    path = (0, *draw(st.sampled_from(paths)))
    parent, key, node = _at(holder, path[:-1]), path[-1], _at(holder, path)
    action = draw(st.sampled_from(["replace", "drop", "add", "grow"]))
    if action == "drop" and isinstance(parent, dict):
        del parent[key]
        return None, f"drop {path[1:]}"
    if action == "grow" and isinstance(node, list):
        fragment = _grown(draw(st.sampled_from([*node[:1], 0.5, None, "x", [0.5]])))
    else:
        fragment = draw(_fragments(document))
    if action == "add" and isinstance(node, dict):
        parent, key = node, draw(st.sampled_from(["extra", "schema_version", ""]))
        path = (*path, key)
    parent[key] = sentinel
    return fragment, f"{path[1:]} = {fragment[:60]}"


@st.composite
def scene_texts(draw: st.DrawFn, document: Any) -> tuple[bytes, tuple[str, ...]]:
    """A scene document's JSON with a few edits (:func:`_scene_edit`), then bytes mutated."""
    holder, fragments, steps = [copy.deepcopy(document)], {}, []
    for index in range(draw(st.integers(1, 3))):
        sentinel = f"\x00fuzz{index}\x00"
        fragment, step = draw(_scene_edit(holder, document, sentinel))
        if fragment is not None:
            fragments[json.dumps(sentinel)] = fragment
        steps.append(step)
    text = json.dumps(holder[0], indent=1)
    for sentinel, fragment in fragments.items():
        text = text.replace(sentinel, fragment)
    data = text.encode()
    for _ in range(draw(st.integers(0, 1))):
        data, step = draw(_byte_mutation(data))
        steps.append(step)
    return data, tuple(steps)


def _round_trips(scene: Any) -> str | None:
    """Whether an accepted scene is a Scene whose own JSON reads back as the same scene."""
    if not isinstance(scene, Scene):
        return f"returned {type(scene).__name__}"
    try:
        again = parse_scene(scene.to_json(), "round trip")
    except SceneFileError as exc:
        return f"accepted, but its own JSON is refused: {exc}"
    return None if again == scene else "accepted, but its JSON reads back as another scene"


@pytest.mark.parametrize("base", ["current", "schema-v0", "schema-v1"])
def test_the_unmutated_scenes_round_trip(base):
    text = json.dumps(scene_documents()[base])
    assert run_bounded(lambda: parse_scene(text, base), (SceneFileError,), _round_trips) is None


@pytest.mark.parametrize("base", ["current", "schema-v0", "schema-v1"])
@FUZZ
@given(data=st.data())
def test_mutated_scenes_give_a_scene_that_round_trips_or_a_scene_file_error(base, data):
    text, steps = data.draw(scene_texts(scene_documents()[base]), label="scene")
    problem = run_bounded(lambda: parse_scene(text, "fuzz.json"), (SceneFileError,), _round_trips)
    assert problem is None, f"{base}: {problem}\n{steps}"


#: Bytes of scene JSON that volvis must handle: a scene may be up to a megabyte long.
LARGE_SCENE_BYTES = 1_000_000


def test_a_scene_of_one_huge_list_is_refused_within_bounds():
    """The worst a megabyte of scene asks of validation: half a million invalid list items."""
    document = copy.deepcopy(scene_documents()["current"])
    document["settings"]["tf1d"]["points"] = "\x00list\x00"
    text = json.dumps(document)
    count = (LARGE_SCENE_BYTES - len(text)) // 2
    text = text.replace(json.dumps("\x00list\x00"), _grown(0, count))
    assert len(text) < LARGE_SCENE_BYTES
    problem = run_bounded(lambda: parse_scene(text, "large.json"), (SceneFileError,), _round_trips)
    assert problem is None


# --- PNG chunks --------------------------------------------------------------------------------

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Sides of grey images of zeros that inflate from a small IDAT: for the scene reader, 81 MB of
#: pixels (243 MB as RGB) it has no need to decode; for the pixel reader, an image it may decode
#: (48 MB as RGB).
BOMB_SIDES = {"read_png_scene": 9000, "read_png": 4000}


def png_chunk(kind: bytes, body: bytes, length: int | None = None) -> bytes:
    """One chunk with its CRC; ``length`` overrides the length field."""
    size = len(body) if length is None else length
    return struct.pack(">I", size) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def png_chunks(data: bytes) -> list[bytes]:
    """The chunks of a well-formed PNG, each with its length, type and CRC."""
    chunks, at = [], len(PNG_SIGNATURE)
    while at < len(data):
        end = at + 12 + struct.unpack(">I", data[at : at + 4])[0]
        chunks.append(data[at:end])
        at = end
    return chunks


@functools.cache
def valid_png() -> bytes:
    """A 6×5 RGB PNG that volvis wrote, carrying the current-schema scene."""
    pixels = (np.arange(90) % 256).reshape(5, 6, 3).astype(np.uint8)
    return encode_png(pixels, Scene.model_validate(scene_documents()["current"]))


@functools.cache
def _bomb_chunks(side: int) -> tuple[bytes, bytes]:
    """IHDR and IDAT of a square grey image of zeros."""
    ihdr = struct.pack(">IIBBBBB", side, side, 8, 0, 0, 0, 0)
    idat = zlib.compress(bytes((side + 1) * side), 9)
    return png_chunk(b"IHDR", ihdr), png_chunk(b"IDAT", idat)


@functools.cache
def _text_bomb() -> bytes:
    """A scene text chunk of 64 MB of spaces, compressed to about 64 kB."""
    return zlib.compress(b" " * 64 * 2**20, 9)


def _itxt(text: bytes, compressed: bool, method: int = 0) -> bytes:
    """The scene's iTXt chunk holding ``text`` (``compressed``: already zlib data)."""
    flags = bytes([compressed, method])
    return png_chunk(b"iTXt", b"volvis:scene\x00" + flags + b"\x00\x00" + text)


_ITXT_CHUNKS = st.one_of(
    st.binary(max_size=40).map(lambda body: png_chunk(b"iTXt", body)),
    st.binary(max_size=40).map(lambda junk: _itxt(junk, True)),
    st.binary(max_size=40).map(lambda junk: _itxt(zlib.compress(junk), True, method=5)),
    st.builds(lambda: _itxt(_text_bomb(), True)),
)
_IHDR_SIZES = st.sampled_from(
    [(2**31 - 1, 1), (1, 2**31 - 1), (100_000, 100_000), (30_000, 3_000), (0, 5), (6, 0)]
)
_IHDR_MODES = st.sampled_from([(8, 2), (16, 6), (1, 0), (8, 3), (7, 2), (8, 9)])


def _with_scene_chunk(chunks: list[bytes], new: bytes) -> list[bytes]:
    """``new`` in place of the scene's iTXt chunk (before IEND when there is none)."""
    if not any(c[4:8] == b"iTXt" for c in chunks):
        return [*chunks[:-1], new, *chunks[-1:]]
    return [new if c[4:8] == b"iTXt" else c for c in chunks]


@st.composite
def _chunk_mutation(
    draw: st.DrawFn, chunks: list[bytes], bomb_side: int
) -> tuple[list[bytes], str]:
    """Change the scene text, IHDR, a chunk's length or CRC; drop or repeat a chunk; a bomb."""
    index = draw(st.integers(0, len(chunks) - 1))
    kind = chunks[index][4:8]
    action = draw(
        st.sampled_from(["scene", "text", "ihdr", "length", "crc", "drop", "repeat", "bomb"])
    )
    if action == "scene":
        text, steps = draw(scene_texts(scene_documents()["current"]))
        compressed = draw(st.booleans())
        new = _itxt(zlib.compress(text) if compressed else text, compressed)
        return _with_scene_chunk(chunks, new), f"scene text {steps}"
    if action == "text":
        new = draw(_ITXT_CHUNKS)
        return _with_scene_chunk(chunks, new), f"iTXt {new[4:60]!r}…"
    if action == "ihdr":
        (width, height), (depth, colour) = draw(_IHDR_SIZES), draw(_IHDR_MODES)
        ihdr = png_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, depth, colour, 0, 0, 0))
        return [ihdr, *chunks[1:]], f"IHDR {width}×{height}, depth {depth}, colour {colour}"
    if action == "length":
        length = draw(st.sampled_from([2**32 - 1, 2**31, 2**24]) | st.integers(0, 2**32 - 1))
        new = png_chunk(kind, chunks[index][8:-4], length)
        return [*chunks[:index], new, *chunks[index + 1 :]], f"{kind!r} length {length}"
    if action == "crc":
        new = chunks[index][:-4] + bytes(4)
        return [*chunks[:index], new, *chunks[index + 1 :]], f"{kind!r} CRC 0"
    if action == "drop":
        return [*chunks[:index], *chunks[index + 1 :]], f"drop {kind!r}"
    if action == "repeat":
        return [*chunks[: index + 1], *chunks[index:]], f"repeat {kind!r}"
    return _bombed(chunks, bomb_side), f"bomb: IHDR {bomb_side}×{bomb_side} grey, its IDAT"


def _bombed(chunks: list[bytes], side: int) -> list[bytes]:
    """The chunks with IHDR and IDAT replaced by :func:`_bomb_chunks`."""
    ihdr, idat = _bomb_chunks(side)
    rest = [c for c in chunks if c[4:8] not in (b"IHDR", b"IDAT", b"IEND")]
    return [ihdr, *rest, idat, png_chunk(b"IEND", b"")]


@st.composite
def png_files(draw: st.DrawFn, bomb_side: int) -> tuple[bytes, tuple[str, ...]]:
    """The valid PNG with one or two chunk mutations, then perhaps damaged bytes."""
    chunks, steps = png_chunks(valid_png()), []
    for _ in range(draw(st.integers(1, 2))):
        chunks, step = draw(_chunk_mutation(chunks, bomb_side))
        steps.append(step)
    data = PNG_SIGNATURE + b"".join(chunks)
    for _ in range(draw(st.integers(0, 1))):
        data, step = draw(_byte_mutation(data))
        steps.append(step)
    return data, tuple(steps)


def _is_scene(result: Any) -> str | None:
    return None if isinstance(result, Scene) else f"returned {type(result).__name__}"


def _is_image(result: Any) -> str | None:
    pixels, text = result
    if not (isinstance(pixels, np.ndarray) and pixels.ndim == 3 and pixels.dtype == np.uint8):
        return f"returned pixels {type(pixels).__name__} {getattr(pixels, 'shape', '')}"
    return None if text is None or isinstance(text, str) else f"returned text {type(text)}"


PNG_READERS = {"read_png_scene": (read_png_scene, _is_scene), "read_png": (read_png, _is_image)}


def png_problem(reader: str, data: bytes) -> str | None:
    """What is wrong with reading a PNG file of ``data``, None when nothing is."""
    read, accept = PNG_READERS[reader]
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "view.png"
        path.write_bytes(data)
        return run_bounded(lambda: read(path), (PngError, SceneFileError), accept)


def test_the_unmutated_png_carries_its_scene():
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "view.png"
        path.write_bytes(valid_png())
        scene = read_png_scene(path)
    assert scene == Scene.model_validate(scene_documents()["current"])


def _huge_ihdr(chunks: list[bytes], side: int) -> list[bytes]:
    ihdr = struct.pack(">IIBBBBB", 100_000, 100_000, 8, 2, 0, 0, 0)
    return [png_chunk(b"IHDR", ihdr), *chunks[1:]]


def _text_bombed(chunks: list[bytes], side: int) -> list[bytes]:
    return _with_scene_chunk(chunks, _itxt(_text_bomb(), True))


def _huge_idat_length(chunks: list[bytes], side: int) -> list[bytes]:
    return [png_chunk(c[4:8], c[8:-4], 2**32 - 1) if c[4:8] == b"IDAT" else c for c in chunks]


@pytest.mark.parametrize("reader", PNG_READERS)
@pytest.mark.parametrize(
    "bomb", [_bombed, _text_bombed, _huge_ihdr, _huge_idat_length], ids=lambda f: f.__name__
)
def test_png_bombs_cost_bounded_memory(reader, bomb):
    data = PNG_SIGNATURE + b"".join(bomb(png_chunks(valid_png()), BOMB_SIDES[reader]))
    assert len(data) < 200_000
    assert png_problem(reader, data) is None


@pytest.mark.parametrize("reader", PNG_READERS)
@FUZZ
@given(data=st.data())
def test_mutated_pngs_give_a_result_or_a_png_or_scene_file_error(reader, data):
    png, steps = data.draw(png_files(BOMB_SIDES[reader]), label="png")
    problem = png_problem(reader, png)
    assert problem is None, f"{reader}: {problem}\n{steps}"
