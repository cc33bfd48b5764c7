"""AVS field files (``.fld``), the VolVis course format: inline data after ``^L^L`` or external.

The header is ASCII ``key=value`` lines (``#`` starts a comment, spaces may surround ``=``,
CRLF allowed) and must start with ``# AVS``. Inline data follows the two form feeds; exactly
``prod(dims)`` values are read and any trailer (AVS writes the extents there) is ignored. The
external form names the data file with ``variable 1 file=NAME filetype=binary skip=N ...``;
it must lie in the header's folder, and its size is checked against the dims before anything
is allocated (``filetype=ascii`` text is parsed in bounded chunks, see :mod:`volvis.io.text`).
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from volvis.io.common import (
    HEADER_LIMIT_BYTES,
    Decoded,
    Progress,
    check_memory,
    data_file,
    file_size,
    finite_numbers,
    format_dims,
    read_block,
    read_start,
    shape_zyx,
)
from volvis.io.errors import VolumeReadError, VolumeReadWarning
from volvis.io.registry import Format
from volvis.io.text import read_text_values, skip_lines

MAGIC = b"# AVS"
SEPARATOR = b"\x0c\x0c"

#: ``data=`` names and their dtypes. ``short`` is read unsigned, as VolVis does, unless
#: ``min_val`` is negative; the ``xdr_`` variants are big-endian.
_TYPES = {
    "byte": "u1",
    "short": "<u2",
    "integer": "<i4",
    "float": "<f4",
    "double": "<f8",
    "xdr_short": ">u2",
    "xdr_integer": ">i4",
    "xdr_float": ">f4",
    "xdr_double": ">f8",
}
_FIELD_KINDS = ("uniform", "rectilinear", "irregular")
_SPACES_AROUND_EQUALS = re.compile(r"\s*=\s*")


@dataclass
class FieldHeader:
    """The parsed text of an AVS field header.

    Attributes
    ----------
    fields
        ``key -> value`` (keys lower-case, values stripped, comments removed).
    variables
        ``variable N`` lines: ``N -> {option: value}``.
    data_offset
        Byte offset of inline data (just after ``^L^L``), or None when there is none.
    """

    fields: dict[str, str] = field(default_factory=dict)
    variables: dict[int, dict[str, str]] = field(default_factory=dict)
    data_offset: int | None = None


def read_fld(path: Path, progress: Progress = None) -> Decoded:
    """Read an AVS field file (inline or external data)."""
    header = read_header(path)
    ndim = _int(path, header.fields, "ndim")
    if ndim not in (2, 3):
        raise VolumeReadError(
            path, f"ndim={ndim}: only 3-D fields (or 2-D, read as one slice) can be shown"
        )
    dims = [_int(path, header.fields, f"dim{axis}") for axis in range(1, ndim + 1)]
    if min(dims) < 1:
        raise VolumeReadError(path, f"dims {format_dims(dims)}: every dim must be at least 1")
    veclen = _int(path, header.fields, "veclen", default=1)
    if veclen != 1:
        raise VolumeReadError(path, f"veclen={veclen}: only scalar fields (veclen=1) can be shown")
    _check_field_kind(path, header.fields)
    dtype = _dtype(path, header.fields)
    spacing, origin = _geometry(path, header.fields, dims)
    shape = shape_zyx(dims, range(ndim))
    check_memory(path, shape, dtype)
    if 1 in header.variables:
        data = _read_external(path, header.variables[1], dtype, shape, progress)
    elif header.data_offset is not None:
        data = _read_inline(path, header.data_offset, dtype, shape, progress)
    else:
        raise VolumeReadError(
            path,
            "no data: the header has neither the two form feeds (^L^L) before inline data "
            "nor a 'variable 1 file=...' line",
        )
    metadata: dict[str, Any] = {"avs_data": header.fields["data"].lower(), "header": header.fields}
    return Decoded(data=data, spacing=spacing, origin=origin, metadata=metadata)


def read_header(path: Path) -> FieldHeader:
    """Read and parse the header text of an AVS field file."""
    head = read_start(path, HEADER_LIMIT_BYTES)
    if not head.startswith(MAGIC):
        raise VolumeReadError(
            path, f"not an AVS field file: it must start with '# AVS', found {head[:16]!r}"
        )
    end = head.find(SEPARATOR)
    if end < 0 and len(head) == HEADER_LIMIT_BYTES:
        raise VolumeReadError(
            path, f"no end of header (^L^L) in the first {HEADER_LIMIT_BYTES:,} bytes"
        )
    text = head if end < 0 else head[:end]
    header = parse_header_text(path, text.decode("latin-1"))
    header.data_offset = None if end < 0 else end + len(SEPARATOR)
    return header


def parse_header_text(path: Path, text: str) -> FieldHeader:
    """Parse header lines: ``key=value``, ``variable N k=v ...``, ``coord N k=v ...``."""
    header = FieldHeader()
    for number, raw_line in enumerate(text.split("\n"), start=1):
        line = raw_line.split("#", 1)[0].strip()
        if not line:
            continue
        first = line.split(None, 1)[0].lower()
        if first in ("variable", "coord"):
            index, options = _parse_file_line(path, number, line)
            if first == "variable":
                header.variables[index] = options
            continue
        key, equals, value = line.partition("=")
        if not equals or not key.strip():
            raise VolumeReadError(path, f"header line {number} is not key=value: {line[:60]!r}")
        header.fields[key.strip().lower()] = value.strip()
    return header


def _parse_file_line(path: Path, number: int, line: str) -> tuple[int, dict[str, str]]:
    """``variable 1 file=a.raw filetype=binary skip=0`` -> ``(1, {"file": "a.raw", ...})``."""
    words = _SPACES_AROUND_EQUALS.sub("=", line).split()
    if len(words) < 2 or not words[1].isdigit():
        raise VolumeReadError(
            path, f"header line {number}: '{words[0]}' must be followed by a number: {line[:60]!r}"
        )
    options: dict[str, str] = {}
    for word in words[2:]:
        key, equals, value = word.partition("=")
        if not equals:
            raise VolumeReadError(
                path, f"header line {number}: {word[:40]!r} is not key=value in {line[:60]!r}"
            )
        options[key.lower()] = value
    return int(words[1]), options


def _int(path: Path, fields: dict[str, str], key: str, default: int | None = None) -> int:
    raw = fields.get(key)
    if raw is None:
        if default is None:
            raise VolumeReadError(path, f"the header has no '{key}='")
        return default
    try:
        return int(raw)
    except ValueError:
        raise VolumeReadError(path, f"{key}={raw[:40]!r} is not a whole number") from None


def _floats(path: Path, fields: dict[str, str], key: str, count: int) -> list[float] | None:
    raw = fields.get(key)
    return None if raw is None else finite_numbers(path, f"{key}={raw[:60]!r}", raw, count)


def _check_field_kind(path: Path, fields: dict[str, str]) -> None:
    kind = fields.get("field", "uniform").lower()
    if kind not in _FIELD_KINDS:
        raise VolumeReadError(
            path, f"field={kind[:40]!r} is unknown (expected {', '.join(_FIELD_KINDS)})"
        )
    if kind != "uniform":
        warnings.warn(
            f"{path}: field={kind}: the point coordinates are ignored; the grid is read as "
            "uniform between min_ext and max_ext",
            VolumeReadWarning,
            stacklevel=4,
        )


def _dtype(path: Path, fields: dict[str, str]) -> np.dtype:
    name = fields.get("data")
    if name is None:
        raise VolumeReadError(path, "the header has no 'data=' (the voxel type)")
    code = _TYPES.get(name.lower())
    if code is None:
        raise VolumeReadError(
            path,
            f"unknown data type data={name[:40]!r} (expected one of {', '.join(_TYPES)})",
        )
    if name.lower().endswith("short") and _min_val_negative(fields):
        code = code.replace("u", "i")
    return np.dtype(code)


def _min_val_negative(fields: dict[str, str]) -> bool:
    words = fields.get("min_val", "").split()
    try:
        return bool(words) and float(words[0]) < 0
    except ValueError:
        return False


def _geometry(
    path: Path, fields: dict[str, str], dims: list[int]
) -> tuple[list[float], list[float]]:
    """Spacing and origin (x, y, z) from ``min_ext``/``max_ext`` (1 and 0 where missing)."""
    count = len(dims)
    low = _floats(path, fields, "min_ext", count)
    high = _floats(path, fields, "max_ext", count)
    spacing, origin = [1.0, 1.0, 1.0], [0.0, 0.0, 0.0]
    if low is None or high is None:
        return spacing, origin
    for axis, (size, start, stop) in enumerate(zip(dims, low, high, strict=True)):
        origin[axis] = start
        if size > 1:
            spacing[axis] = (stop - start) / (size - 1)
            if not (math.isfinite(spacing[axis]) and spacing[axis] > 0):
                raise VolumeReadError(
                    path,
                    f"min_ext/max_ext give spacing {spacing[axis]:g} along axis {axis + 1}; "
                    "it must be positive",
                )
    return spacing, origin


def _read_inline(
    path: Path, offset: int, dtype: np.dtype, shape: tuple[int, int, int], progress: Progress
) -> np.ndarray:
    return read_block(path, offset, dtype, shape, progress, exact=False)


def _read_external(
    path: Path,
    options: dict[str, str],
    dtype: np.dtype,
    shape: tuple[int, int, int],
    progress: Progress,
) -> np.ndarray:
    """Read ``variable 1 file=NAME filetype=binary|ascii skip=.. offset=.. stride=..``."""
    name = options.get("file")
    if not name:
        raise VolumeReadError(path, "'variable 1' has no file=NAME")
    source = data_file(path, name, "external data file")
    skip = _option_int(path, options, "skip", 0)
    offset = _option_int(path, options, "offset", 0)
    stride = _option_int(path, options, "stride", 1)
    if min(skip, offset) < 0 or stride < 1:
        raise VolumeReadError(
            path, f"variable 1: skip={skip}, offset={offset}, stride={stride} are out of range"
        )
    filetype = options.get("filetype", "binary").lower()
    if filetype == "ascii":
        return _read_ascii(source, dtype, shape, skip, offset, stride, progress)
    if filetype != "binary":
        raise VolumeReadError(
            path, f"variable 1: filetype={filetype[:20]!r} is unknown (binary or ascii)"
        )
    count = math.prod(shape)
    span = (count - 1) * stride + 1
    start = skip + offset * dtype.itemsize
    what = f"{format_dims(shape[::-1])} {dtype.name} (stride {stride})"
    values = read_block(source, start, dtype, (span,), progress, exact=False, what=what)
    return np.ascontiguousarray(values[::stride]).reshape(shape)


def _read_ascii(
    source: Path,
    dtype: np.dtype,
    shape: tuple[int, int, int],
    skipped_lines: int,
    offset: int,
    stride: int,
    progress: Progress,
) -> np.ndarray:
    """Whitespace-separated numbers after ``skipped_lines`` lines; every ``stride``-th one
    from the ``offset``-th on."""
    what = f"{format_dims(shape[::-1])} {dtype.name} (offset {offset}, stride {stride})"
    with open(source, "rb") as stream:
        skip_lines(source, stream, skipped_lines, f"variable 1: skip={skipped_lines}")
        values = read_text_values(
            source,
            stream,
            np.dtype(np.float64),
            math.prod(shape),
            available_bytes=file_size(source) - stream.tell(),
            what=what,
            offset=offset,
            stride=stride,
            exact=False,
            progress=progress,
        )
    return values.astype(dtype.newbyteorder("=")).reshape(shape)


def _option_int(path: Path, options: dict[str, str], key: str, default: int) -> int:
    raw = options.get(key)
    if raw is None:
        return default
    try:
        return int(raw)
    except ValueError:
        raise VolumeReadError(
            path, f"variable 1: {key}={raw[:20]!r} is not a whole number"
        ) from None


def _is_fld(head: bytes) -> bool:
    return head.startswith(MAGIC)


FORMAT = Format(
    key="fld",
    name="AVS field",
    suffixes=(".fld",),
    description="AVS field file (VolVis course data), inline or external data",
    read=read_fld,
    magic=_is_fld,
)
