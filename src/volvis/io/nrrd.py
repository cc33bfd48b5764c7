"""NRRD (``.nrrd``) and detached NRRD headers (``.nhdr``).

pynrrd parses the header; the data is decoded here, each file checked against what the header
needs before anything is allocated: raw, gzip and bzip2 (inflated with a hard cap, see
:mod:`volvis.io.inflate`) and ascii (parsed in bounded chunks, see :mod:`volvis.io.text`), with
``line skip`` and ``byte skip``. A detached header may split its data over several files,
named by a printf pattern (``data file: slice.%03d 1 93 1 [subdim]``) or listed after
``data file: LIST [subdim]``; every data file must lie in the header's folder (see
:func:`volvis.io.common.data_file`).
A patient ``space`` (LPS, RAS, LAS) with ``space directions`` is recorded as
``metadata["patient_axes"]`` (``Volume.patient_axes``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from volvis.io.common import (
    HEADER_LIMIT_BYTES,
    Decoded,
    Progress,
    check_data_size,
    check_memory,
    data_file,
    file_size,
    format_dims,
    grid_shape,
    read_into,
    report,
    shape_zyx,
)
from volvis.io.errors import VolumeReadError
from volvis.io.inflate import inflate
from volvis.io.registry import Format
from volvis.io.text import read_text_values, skip_lines
from volvis.model.volume import PATIENT_AXES

MAGIC = b"NRRD000"

_TYPE_NAMES = {
    "i1": ("signed char", "int8", "int8_t"),
    "u1": ("uchar", "unsigned char", "uint8", "uint8_t"),
    "i2": ("short", "short int", "signed short", "signed short int", "int16", "int16_t"),
    "u2": ("ushort", "unsigned short", "unsigned short int", "uint16", "uint16_t"),
    "i4": ("int", "signed int", "int32", "int32_t"),
    "u4": ("uint", "unsigned int", "uint32", "uint32_t"),
    "i8": (
        "longlong",
        "long long",
        "long long int",
        "signed long long",
        "signed long long int",
        "int64",
        "int64_t",
    ),
    "u8": ("ulonglong", "unsigned long long", "unsigned long long int", "uint64", "uint64_t"),
    "f4": ("float",),
    "f8": ("double",),
}
_TYPES = {name: code for code, names in _TYPE_NAMES.items() for name in names}
_DATA_FILE_FIELDS = ("data file", "datafile")
#: The most data files a printf pattern may name: as many as a LIST within the header limit can.
MAX_DATA_FILES = HEADER_LIMIT_BYTES // 2
#: One integer conversion of a printf pattern, at most 99 characters wide.
_CONVERSION = re.compile(r"%[-+ #0]*\d{0,2}(\.\d{1,2})?[diouxX]")
#: encoding (as NRRD writes it) -> how it is read: raw, ascii, or an inflate codec.
_ENCODINGS = {
    "raw": "raw",
    "ascii": "ascii",
    "text": "ascii",
    "txt": "ascii",
    "gzip": "gzip",
    "gz": "gzip",
    "bzip2": "bzip2",
    "bz2": "bzip2",
}
#: Encodings NRRD defines that are not read (pynrrd reads none of them either).
_UNSUPPORTED = ("hex", "zrl")


def read_nrrd(path: Path, progress: Progress = None) -> Decoded:
    """Read an attached (``.nrrd``) or detached (``.nhdr``) NRRD volume."""
    lines, data_start, file_list = _header_lines(path)
    header = _parse(path, lines)
    sizes = [int(s) for s in header["sizes"]]
    if int(header["dimension"]) != len(sizes):
        raise VolumeReadError(
            path, f"dimension: {header['dimension']} but sizes has {len(sizes)} entries"
        )
    layout = _layout(path, header)
    dtype = _dtype(path, header, layout)
    axes = grid_shape(path, sizes)
    shape = shape_zyx(sizes, axes)
    check_memory(path, shape, dtype)
    files, subdim = _data_files(path, header, sizes, file_list)
    if files:
        data = _read_files(files, sizes[:subdim], layout, dtype, progress)
    else:
        data = _read_data(path, data_start, sizes, layout, dtype, progress)
    spacing, origin = _geometry(header, axes)
    metadata: dict[str, Any] = {"nrrd_type": header["type"], "encoding": header["encoding"]}
    if files:
        metadata["data_files"] = len(files)
    unit = _length_unit(header, axes)
    if unit is not None:
        metadata["spacing_unit"] = unit
    patient_axes = _patient_axes(header, axes)
    if patient_axes is not None:
        metadata[PATIENT_AXES] = patient_axes
    return Decoded(data=data.reshape(shape), spacing=spacing, origin=origin, metadata=metadata)


def _header_lines(path: Path) -> tuple[list[str], int, list[str]]:
    """Header lines (up to a blank line or the end), where data starts, and a LIST of files."""
    lines: list[str] = []
    with open(path, "rb") as stream:
        magic = stream.readline(64)
        if not magic:
            raise VolumeReadError(path, "the file is empty")
        if not magic.startswith(MAGIC):
            raise VolumeReadError(
                path, f"not a NRRD file: it must start with 'NRRD000', found {magic[:16]!r}"
            )
        lines.append(magic.decode("latin-1").strip())
        listing = False
        while True:
            raw = stream.readline(HEADER_LIMIT_BYTES)
            if stream.tell() > HEADER_LIMIT_BYTES:
                raise VolumeReadError(
                    path,
                    f"no end of header (a blank line) in the first {HEADER_LIMIT_BYTES:,} bytes",
                )
            text = raw.decode("latin-1").rstrip()
            if not text:
                break
            if ":" not in text and not text.startswith("#") and not listing:
                raise VolumeReadError(
                    path, f"header line {len(lines) + 1} is not 'field: value': {text[:60]!r}"
                )
            lines.append(text)
            listing = listing or _is_list_line(text)  # file names follow, one a line
        data_start = stream.tell()
    for index, line in enumerate(lines):
        if _is_list_line(line):
            listed = [n.strip() for n in lines[index + 1 :] if n.strip() and n[0] != "#"]
            return lines[: index + 1], data_start, listed
    return lines, data_start, []


def _is_list_line(line: str) -> bool:
    name, _, value = line.partition(":")
    return name.strip().lower() in _DATA_FILE_FIELDS and value.strip().upper().startswith("LIST")


def _parse(path: Path, lines: list[str]) -> dict[str, Any]:
    """The header fields, parsed by pynrrd."""
    import nrrd

    try:
        header = dict(nrrd.read_header(lines))
    except (nrrd.NRRDError, ValueError, TypeError, IndexError) as exc:
        raise VolumeReadError(path, f"bad NRRD header: {exc}") from exc
    missing = [f for f in ("type", "dimension", "sizes", "encoding") if f not in header]
    if missing:
        raise VolumeReadError(path, f"the NRRD header lacks the field(s): {', '.join(missing)}")
    return header


@dataclass(frozen=True)
class _Layout:
    """How each data file stores its values.

    Attributes
    ----------
    encoding
        ``"raw"``, ``"ascii"`` or a codec of :mod:`volvis.io.inflate` (``"gzip"``, ``"bzip2"``).
    line_skip
        Lines of the file skipped before the data (before any decompression).
    byte_skip
        Bytes skipped then: of the file (raw, ascii) or of the inflated data (gzip, bzip2);
        -1 (raw only): the data is the last bytes of the file.
    """

    encoding: str
    line_skip: int
    byte_skip: int


def _layout(path: Path, header: dict[str, Any]) -> _Layout:
    """The encoding and skips of the header, checked."""
    written = str(header["encoding"])
    encoding = _ENCODINGS.get(written.lower())
    if encoding is None:
        known = "is not supported" if written.lower() in _UNSUPPORTED else "is unknown"
        raise VolumeReadError(
            path,
            f"cannot decode the NRRD data: encoding {written[:20]!r} {known} "
            "(raw, gzip, bzip2 or ascii)",
        )
    line_skip = int(header.get("line skip", header.get("lineskip", 0)))
    byte_skip = int(header.get("byte skip", header.get("byteskip", 0)))
    if line_skip < 0:
        raise VolumeReadError(path, f"line skip: {line_skip} must be 0 or more")
    if byte_skip < -1 or (byte_skip == -1 and encoding != "raw"):
        raise VolumeReadError(
            path, f"byte skip: {byte_skip} must be 0 or more (or -1 with raw encoding)"
        )
    return _Layout(encoding, line_skip, byte_skip)


def _dtype(path: Path, header: dict[str, Any], layout: _Layout) -> np.dtype:
    code = _TYPES.get(str(header["type"]).lower())
    if code is None:
        raise VolumeReadError(path, f"NRRD type {header['type']!r} is not supported")
    if code[1] == "1" or layout.encoding == "ascii":
        return np.dtype(code)
    endian = str(header.get("endian", "")).lower()
    if endian not in ("little", "big"):
        raise VolumeReadError(path, f"endian: {endian!r} (little or big) is needed for {code}")
    return np.dtype(("<" if endian == "little" else ">") + code)


def _data_files(
    path: Path, header: dict[str, Any], sizes: list[int], listed: list[str]
) -> tuple[list[Path], int]:
    """The data files (empty when the data is attached) and the dimension of each file's slab."""
    value = next((str(header[f]) for f in _DATA_FILE_FIELDS if f in header), None)
    dimension = len(sizes)
    if value is None:
        return [], dimension
    words = value.split()
    if words and words[0].upper() == "LIST":
        subdim = _subdim(path, words[1:2], dimension)
        names = listed
    elif len(words) in (4, 5) and all(_is_int(w) for w in words[1:]):
        subdim = _subdim(path, words[4:5], dimension)
        names = _pattern_names(path, words[:4], math.prod(sizes[subdim:]))
    else:
        return [data_file(path, value)], dimension
    expected = math.prod(sizes[subdim:])
    if len(names) != expected:
        raise VolumeReadError(
            path,
            f"the header names {len(names)} data files, but sizes {format_dims(sizes)} with "
            f"{subdim}-D slabs need {expected}",
        )
    return [data_file(path, name) for name in names], subdim


def _subdim(path: Path, words: list[str], dimension: int) -> int:
    if not words:
        return dimension - 1
    subdim = int(words[0]) if _is_int(words[0]) else 0
    if not 1 <= subdim <= dimension:
        raise VolumeReadError(path, f"data file subdim {words[0]!r} must be 1..{dimension}")
    return subdim


def _pattern_names(path: Path, words: list[str], expected: int) -> list[str]:
    """``fmt min max step`` -> the file names, ``fmt % i`` for i = min, min+step, ... max."""
    pattern, first, last, step = words[0], int(words[1]), int(words[2]), int(words[3])
    if step == 0 or (last - first) * step < 0:
        raise VolumeReadError(path, f"data file range {first} {last} {step} is empty")
    count = (last - first) // step + 1
    if count != expected:
        raise VolumeReadError(
            path, f"the data file pattern gives {count} files but the sizes need {expected}"
        )
    if count > MAX_DATA_FILES:
        raise VolumeReadError(
            path,
            f"the data file pattern gives {count:,} files; at most {MAX_DATA_FILES:,} are read",
        )
    literal = pattern.replace("%%", "")
    if literal.count("%") != 1 or not _CONVERSION.match(literal, literal.find("%")):
        raise VolumeReadError(
            path, f"data file pattern {pattern!r} needs exactly one integer format such as %d"
        )
    return [pattern % index for index in range(first, last + (1 if step > 0 else -1), step)]


def _is_int(word: str) -> bool:
    return word.lstrip("+-").isdigit()


def _read_files(
    files: list[Path],
    slab_sizes: list[int],
    layout: _Layout,
    dtype: np.dtype,
    progress: Progress,
) -> np.ndarray:
    """Decode each data file into its slab of one output array."""
    if len(files) == 1:  # one detached file: no copy into a second array
        return _read_data(files[0], 0, slab_sizes, layout, dtype, progress)
    out = np.empty((len(files), math.prod(slab_sizes)), dtype=dtype)
    for index, source in enumerate(files):
        out[index] = _read_data(source, 0, slab_sizes, layout, dtype, None)
        report(progress, (index + 1) / len(files))
    return out


def _read_data(
    source: Path,
    start: int,
    sizes: list[int],
    layout: _Layout,
    dtype: np.dtype,
    progress: Progress,
) -> np.ndarray:
    """The ``sizes`` values (fastest first) that ``source`` holds from byte ``start`` on, as a
    flat array."""
    count = math.prod(sizes)
    needed = count * dtype.itemsize
    what = f"{format_dims(sizes)} {dtype.name}"
    with open(source, "rb") as stream:
        stream.seek(start)
        skip_lines(source, stream, layout.line_skip, f"line skip: {layout.line_skip}")
        begin = stream.tell()
        available = file_size(source) - begin
        if layout.encoding == "raw":
            stream.seek(begin + _raw_skip(source, available, needed, layout.byte_skip, what))
            return read_into(source, stream, dtype, (count,), progress)
        if layout.encoding == "ascii":
            stream.seek(begin + layout.byte_skip)
            return read_text_values(
                source,
                stream,
                dtype,
                count,
                available_bytes=available - layout.byte_skip,
                what=what,
                progress=progress,
            )
        inflated = inflate(
            source,
            stream,
            layout.encoding,
            needed,
            packed_bytes=available,
            skip_bytes=layout.byte_skip,
            progress=progress,
        )
        return inflated.view(dtype)


def _raw_skip(source: Path, available: int, needed: int, byte_skip: int, what: str) -> int:
    """Bytes before raw data of ``needed`` bytes, checked against the ``available`` ones;
    ``byte skip: -1``: the data is the last bytes of the file."""
    if byte_skip == -1:
        check_data_size(source, available, needed, what, exact=False)
        return available - needed
    check_data_size(source, available - byte_skip, needed, what)
    return byte_skip


def _length_unit(header: dict[str, Any], axes: tuple[int, ...]) -> str | None:
    """The unit of the spacing: ``space units`` (of the world axes), else the grid axes'
    ``units``, when they name one unit; None when the header names none or several."""
    units = header.get("space units")
    if units is None:
        per_axis = header.get("units")
        units = [per_axis[axis] for axis in axes if axis < len(per_axis)] if per_axis else []
    names = {str(unit).strip() for unit in units} - {"", "???", "none"}
    return names.pop() if len(names) == 1 else None


#: NRRD's patient spaces (``space``, full or abbreviated) and the signs that turn their axes
#: into LPS.
_PATIENT_SPACES = {
    name: signs
    for names, signs in (
        (("left-posterior-superior", "lps"), (1.0, 1.0, 1.0)),
        (("right-anterior-superior", "ras"), (-1.0, -1.0, 1.0)),
        (("left-anterior-superior", "las"), (1.0, -1.0, 1.0)),
    )
    for name in names
}


def _patient_axes(header: dict[str, Any], axes: tuple[int, ...]) -> list[list[float]] | None:
    """Unit LPS directions of the x, y and z axes (``Volume.patient_axes``) from ``space`` and
    ``space directions``; None unless the space is a patient's and every direction is given."""
    signs = _PATIENT_SPACES.get(str(header.get("space", "")).strip().lower())
    directions = _directions(header)
    if signs is None or directions is None or directions.shape[1] != 3:
        return None
    rows = [directions[axis] * signs for axis in axes if axis < len(directions)]
    if len(rows) == 2:
        rows.append(np.cross(rows[0], rows[1]))
    lengths = [float(np.linalg.norm(row)) for row in rows]
    if len(rows) != 3 or not all(math.isfinite(n) and n > 0 for n in lengths):
        return None
    return [(row / n).tolist() for row, n in zip(rows, lengths, strict=True)]


def _geometry(header: dict[str, Any], axes: tuple[int, ...]) -> tuple[list[float], list[float]]:
    """Spacing from ``spacings`` or ``space directions``; origin from ``space origin``."""
    directions = _directions(header)
    spacing = [1.0, 1.0, 1.0]
    origin = [0.0, 0.0, 0.0]
    spacings = header.get("spacings")
    for slot, axis in enumerate(axes):
        if spacings is not None and axis < len(spacings):
            spacing[slot] = _positive_or_one(float(spacings[axis]))
        elif directions is not None and axis < len(directions):
            spacing[slot] = _positive_or_one(float(np.linalg.norm(directions[axis])))
    space_origin = header.get("space origin")
    if space_origin is not None and np.all(np.isfinite(space_origin)):
        for slot, axis in enumerate(axes):
            origin[slot] = _along_axis(np.asarray(space_origin, float), directions, axis, slot)
    return spacing, origin


def _directions(header: dict[str, Any]) -> np.ndarray | None:
    value = header.get("space directions")
    if value is None:
        return None
    try:
        return np.asarray(value, dtype=float).reshape(len(header["sizes"]), -1)
    except (TypeError, ValueError):
        return None


def _along_axis(origin: np.ndarray, directions: np.ndarray | None, axis: int, slot: int) -> float:
    """Component of the space origin along a grid axis (its own direction, when known)."""
    if directions is not None and axis < len(directions):
        direction = directions[axis]
        length = float(np.linalg.norm(direction)) if np.all(np.isfinite(direction)) else 0.0
        if length > 0 and direction.shape == origin.shape:
            return float(origin @ direction / length)
    return float(origin[slot]) if slot < len(origin) else 0.0


def _positive_or_one(value: float) -> float:
    return value if math.isfinite(value) and value > 0 else 1.0


def _is_nrrd(head: bytes) -> bool:
    return head.startswith(MAGIC)


FORMAT = Format(
    key="nrrd",
    name="NRRD",
    suffixes=(".nrrd", ".nhdr"),
    description="NRRD, attached or detached header (raw, gzip, bzip2, ASCII; slice-file lists)",
    read=read_nrrd,
    magic=_is_nrrd,
)
