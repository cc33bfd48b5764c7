"""NRRD (``.nrrd``) and detached NRRD headers (``.nhdr``), via pynrrd.

pynrrd parses the header and decodes each data file. What it lacks is done here: a detached
header whose data is split over several files, named by a printf pattern
(``data file: slice.%03d 1 93 1 [subdim]``) or listed after ``data file: LIST [subdim]``.
A patient ``space`` (LPS, RAS, LAS) with ``space directions`` is recorded as
``metadata["patient_axes"]`` (``Volume.patient_axes``).
"""

from __future__ import annotations

import math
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
    report,
    shape_zyx,
)
from volvis.io.errors import VolumeReadError
from volvis.io.registry import Format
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
#: A gzip stream ends with CRC-32 and the inflated size, four bytes each.
_GZIP_TRAILER_BYTES = 8


def read_nrrd(path: Path, progress: Progress = None) -> Decoded:
    """Read an attached (``.nrrd``) or detached (``.nhdr``) NRRD volume."""
    lines, data_start, file_list = _header_lines(path)
    header = _parse(path, lines)
    sizes = [int(s) for s in header["sizes"]]
    if int(header["dimension"]) != len(sizes):
        raise VolumeReadError(
            path, f"dimension: {header['dimension']} but sizes has {len(sizes)} entries"
        )
    dtype = _dtype(path, header)
    axes = grid_shape(path, sizes)
    shape = shape_zyx(sizes, axes)
    check_memory(path, shape, dtype)
    files, subdim = _data_files(path, header, sizes, file_list)
    if files:
        data = _read_files(path, header, sizes, subdim, files, dtype, progress)
    else:
        data = _read_attached(path, header, data_start, sizes, dtype)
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


def _dtype(path: Path, header: dict[str, Any]) -> np.dtype:
    code = _TYPES.get(str(header["type"]).lower())
    if code is None:
        raise VolumeReadError(path, f"NRRD type {header['type']!r} is not supported")
    if code[1] == "1" or str(header["encoding"]).lower() in ("ascii", "text", "txt"):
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
    try:
        return [pattern % index for index in range(first, last + (1 if step > 0 else -1), step)]
    except (TypeError, ValueError):
        raise VolumeReadError(
            path, f"data file pattern {pattern!r} needs exactly one integer format such as %d"
        ) from None


def _is_int(word: str) -> bool:
    return word.lstrip("+-").isdigit()


def _read_files(
    path: Path,
    header: dict[str, Any],
    sizes: list[int],
    subdim: int,
    files: list[Path],
    dtype: np.dtype,
    progress: Progress,
) -> np.ndarray:
    """Decode each data file with pynrrd into its slab of one output array."""
    slab_sizes = sizes[:subdim]
    slab_header = {k: v for k, v in header.items() if k not in _DATA_FILE_FIELDS}
    slab_header.update(sizes=np.array(slab_sizes), dimension=subdim)
    if len(files) == 1:  # one detached file: no copy into a second array
        return _read_slab(files[0], slab_header, dtype)
    out = np.empty((len(files), math.prod(slab_sizes)), dtype=dtype)
    for index, source in enumerate(files):
        out[index] = _read_slab(source, slab_header, dtype).reshape(-1)
        report(progress, (index + 1) / len(files))
    return out


def _read_slab(source: Path, slab_header: dict[str, Any], dtype: np.dtype) -> np.ndarray:
    """One data file holding ``slab_header["sizes"]`` values."""
    slab_header["data file"] = str(source)
    sizes = [int(s) for s in slab_header["sizes"]]
    needed = math.prod(sizes) * dtype.itemsize
    _check_sizes(source, slab_header, file_size(source), needed, dtype, sizes)
    return _decode(source, slab_header, None)


def _read_attached(
    path: Path, header: dict[str, Any], start: int, sizes: list[int], dtype: np.dtype
) -> np.ndarray:
    needed = math.prod(sizes) * dtype.itemsize
    _check_sizes(path, header, file_size(path) - start, needed, dtype, sizes)
    with open(path, "rb") as stream:
        stream.seek(start)
        return _decode(path, header, stream)


def _check_sizes(
    path: Path, header: dict[str, Any], available: int, needed: int, dtype: np.dtype, sizes: list
) -> None:
    """Compare sizes before decoding where the file tells: raw data, or gzip's size trailer."""
    byte_skip = int(header.get("byte skip", header.get("byteskip", 0)))
    line_skip = int(header.get("line skip", header.get("lineskip", 0)))
    if line_skip != 0 or byte_skip < 0:
        return
    what = f"{format_dims(sizes)} {dtype.name}"
    encoding = str(header["encoding"]).lower()
    if encoding == "raw":
        check_data_size(path, available - byte_skip, needed, what)
    elif encoding in ("gzip", "gz") and available >= _GZIP_TRAILER_BYTES:
        inflated = _gzip_inflated_size(path)
        if inflated != (needed + byte_skip) % 2**32:
            raise VolumeReadError(
                path,
                f"{what} needs {needed + byte_skip:,} bytes of data, but the gzip size trailer "
                f"says {inflated:,} (modulo 4 GiB): the data is truncated or does not match",
            )


def _gzip_inflated_size(path: Path) -> int:
    """The size a gzip stream records in its last four bytes (modulo 2**32)."""
    with open(path, "rb") as stream:
        stream.seek(-4, 2)
        return int.from_bytes(stream.read(4), "little")


def _decode(path: Path, header: dict[str, Any], stream: Any) -> np.ndarray:
    import nrrd

    try:
        return nrrd.read_data(header, stream, str(path), index_order="C")
    except (nrrd.NRRDError, ValueError, OSError, EOFError) as exc:
        raise VolumeReadError(path, f"cannot decode the NRRD data: {exc}") from exc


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
