"""TIFF stacks via tifffile: a multi-page ``.tif``/``.tiff`` file, or a folder of 2-D TIFF slices.

Pages (or the files of a folder, in natural number order) are the z slices. Spacing comes from
the ``spacing`` option, else from ImageJ metadata (resolution tags and ``spacing``), else 1.

Before a page is decoded, the size its tags declare is checked against the memory available now
and against what the file can hold: all of it uncompressed, or its bytes times the largest
expansion of a codec that has one (deflate, LZW, PackBits). The slices of a folder must all
declare the first one's size and type. Damage that tifffile only logs is an error; what it
warns is a VolumeReadWarning; neither is printed.
"""

from __future__ import annotations

import math
import re
import struct
import warnings
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from volvis.io.common import (
    MAPPED_READS,
    Decoded,
    Progress,
    check_memory,
    file_size,
    format_bytes,
    format_dims,
    grid_shape,
    release_pages,
    report,
    shape_zyx,
    spacing_option,
    stack_array,
)
from volvis.io.errors import VolumeReadError, VolumeReadWarning
from volvis.io.inflate import MAX_DEFLATE_RATIO
from volvis.io.library_notes import caught_notes
from volvis.io.registry import Format

SUFFIXES = (".tif", ".tiff")
_MAGICS = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")
_UNCOMPRESSED = 1
#: Largest expansion (decoded bytes per stored byte) of the TIFF compressions that have one, by
#: Compression tag value: deflate (8, 32946); LZW (5), whose codes of 9 bits or more stand for
#: strings of at most 4096 bytes; PackBits (32773), whose 2-byte runs give 128 bytes.
_MAX_RATIOS = {8: MAX_DEFLATE_RATIO, 32946: MAX_DEFLATE_RATIO, 5: 4096 * 8 // 9, 32773: 64}
#: The deflate compressions (Compression tag values).
_DEFLATE = frozenset({8, 32946})
#: What tifffile raises on a damaged file (TiffFileError is a ValueError). Not every Exception:
#: the progress callback's cancel must pass through.
_TIFFFILE_ERRORS = (
    ValueError,
    OSError,
    EOFError,
    IndexError,
    KeyError,
    TypeError,
    ZeroDivisionError,
    OverflowError,
    AssertionError,
    RuntimeError,
    struct.error,
)


def read_tiff(path: Path, progress: Progress = None, *, spacing: Any = None) -> Decoded:
    """Read a multi-page TIFF file or a folder of single-page TIFF slices."""
    if path.is_dir():
        data, found_spacing = _read_folder(path, progress), (1.0, 1.0, 1.0)
    else:
        data, found_spacing = _read_file(path)
        report(progress, 1.0)
    return Decoded(
        data=data,
        spacing=spacing_option(path, spacing, found_spacing),
        metadata={"tiff_pages": int(data.shape[0])},
    )


@contextmanager
def _reading(path: Path) -> Iterator[Any]:
    """The open file; tifffile's errors, and damage it only logs, as one VolumeReadError."""
    import tifffile

    try:
        with caught_notes("tifffile") as notes, tifffile.TiffFile(path) as tif:
            yield tif
    except VolumeReadError:
        raise
    except _TIFFFILE_ERRORS as exc:
        detail = str(exc) or type(exc).__name__
        raise VolumeReadError(path, f"cannot read the TIFF file: {detail}") from exc
    if notes.logged:
        raise VolumeReadError(path, f"the TIFF file is damaged: {notes.logged[0]}")
    for message in notes.warned:
        warnings.warn(f"{path}: tifffile: {message}", VolumeReadWarning, stacklevel=5)


def _read_file(path: Path) -> tuple[np.ndarray, tuple[float, float, float]]:
    with _reading(path) as tif:
        series = tif.series[0]
        shape = _volume_shape(path, series.shape, series.axes)
        stored = np.dtype(series.dtype).newbyteorder(tif.byteorder)
        mappable = series.dataoffset is not None and stored.isnative  # contiguous, uncompressed
        check_memory(path, shape, series.dtype, mappable=True)  # streamed when converting
        _check_declared_size(path, series)
        _check_deflate_segments(path, tif, series)
        if mappable and MAPPED_READS.get():
            data = np.memmap(path, dtype=stored, mode="r", offset=series.dataoffset, shape=shape)
        else:
            data = stack_array(path, shape, series.dtype)
            series.asarray(out=data.reshape(series.shape))
        found_spacing = _imagej_spacing(tif)
    return data, found_spacing


def _check_declared_size(path: Path, series: Any) -> None:
    """Refuse pages declaring more bytes than the file's bytes can decode to."""
    page = series.keyframe
    compression = int(page.compression)
    ratio = 1 if compression == _UNCOMPRESSED else _MAX_RATIOS.get(compression)
    if ratio is None:
        return  # a codec without a bound: the memory check is all there is
    declared = math.ceil(math.prod(series.shape) * page.bitspersample / 8)
    stored = file_size(path)
    if declared <= stored * ratio:
        return
    what = f"the TIFF pages declare {format_dims(series.shape[::-1])} {series.dtype}"
    if ratio == 1:
        raise VolumeReadError(
            path, f"truncated: {what} ({declared:,} bytes), but the file holds only {stored:,}"
        )
    raise VolumeReadError(
        path,
        f"{what} ({format_bytes(declared)}), but the file's {stored:,} bytes of "
        f"{page.compression.name.lower()} data decode to at most {format_bytes(stored * ratio)}",
    )


def _check_deflate_segments(path: Path, tif: Any, series: Any) -> None:
    """Refuse a deflate strip or tile that inflates to more than one strip or tile holds.

    tifffile, without imagecodecs, inflates a segment whole before cutting it to size, so a few
    megabytes could expand to gigabytes; each segment is therefore inflated here first, capped
    at its size (twice the inflating work, never more memory than one segment).
    """
    page = series.keyframe
    if int(page.compression) not in _DEFLATE or page.fillorder != 1:
        return
    cap = min(math.prod(page.chunks), math.prod(page.shape)) * math.ceil(page.bitspersample / 8)
    for number, frame in enumerate(series.pages):
        if frame is None:
            continue
        segments = tif.filehandle.read_segments(frame.dataoffsets, frame.databytecounts)
        for data, _ in segments:
            if data and _inflates_beyond(data, cap):
                raise VolumeReadError(
                    path,
                    f"a deflate strip or tile of page {number} inflates to more than the "
                    f"{cap:,} bytes its tags allow",
                )


def _inflates_beyond(data: bytes, cap: int) -> bool:
    """Whether zlib ``data`` inflates to more than ``cap`` bytes (corrupt data: False, tifffile
    says what is wrong with it)."""
    try:
        return len(zlib.decompressobj().decompress(data, cap + 1)) > cap
    except zlib.error:
        return False


def _volume_shape(path: Path, shape: tuple[int, ...], axes: str) -> tuple[int, int, int]:
    """``(nz, ny, nx)`` from a tifffile series; colour samples are refused."""
    if "S" in axes and shape[axes.index("S")] > 1:
        raise VolumeReadError(
            path, "colour TIFF images (several samples per pixel) are not supported"
        )
    sizes_xyz = list(reversed(shape))
    return shape_zyx(sizes_xyz, grid_shape(path, sizes_xyz, f"the TIFF series ({axes})"))


def _imagej_spacing(tif: Any) -> tuple[float, float, float]:
    """Voxel size from ImageJ metadata: 1/resolution in x and y, ``spacing`` in z."""
    meta = tif.imagej_metadata
    if not meta:
        return (1.0, 1.0, 1.0)
    tags = tif.pages[0].tags
    sizes = [_per_pixel(tags.get(name)) for name in ("XResolution", "YResolution")]
    depth = float(meta.get("spacing", 1.0) or 1.0)
    return (sizes[0], sizes[1], depth if depth > 0 else 1.0)


def _per_pixel(tag: Any) -> float:
    """Physical size of one pixel from a resolution tag (pixels per unit), 1 when unknown."""
    try:
        numerator, denominator = tag.value
        return float(denominator) / float(numerator) if numerator > 0 and denominator > 0 else 1.0
    except (AttributeError, TypeError, ValueError, ZeroDivisionError):
        return 1.0


def _natural_key(path: Path) -> list[Any]:
    """Sort key that orders ``slice2`` before ``slice10``."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


def slice_files(folder: Path) -> list[Path]:
    """The TIFF files of a folder in natural order."""
    try:
        files = [p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in SUFFIXES]
    except OSError:
        return []
    return sorted(files, key=_natural_key)


def _read_folder(folder: Path, progress: Progress) -> np.ndarray:
    """Stack the folder's slices; each declares the first one's size before it is decoded."""
    files = slice_files(folder)
    if not files:
        raise VolumeReadError(folder, "the folder holds no TIFF files")
    out: np.ndarray | None = None
    for index, file in enumerate(files):
        with _reading(file) as tif:
            series = tif.series[0]
            shape = tuple(int(s) for s in series.shape if s != 1)
            if out is None:
                if len(shape) != 2:
                    raise VolumeReadError(file, f"a slice must be a 2-D grey image, not {shape}")
                check_memory(folder, (len(files), *shape), series.dtype, mappable=True)
                out = stack_array(folder, (len(files), *shape), series.dtype)
            if shape != out.shape[1:] or series.dtype != out.dtype:
                raise VolumeReadError(
                    file,
                    f"slice of {format_dims(shape[::-1])} {series.dtype}, but the first one is "
                    f"{format_dims(out.shape[:0:-1])} {out.dtype}",
                )
            _check_declared_size(file, series)
            _check_deflate_segments(file, tif, series)
            series.asarray(out=out[index])
        release_pages(out, index + 1)
        report(progress, (index + 1) / len(files))
    assert out is not None
    return out


def _is_tiff(head: bytes) -> bool:
    return head[:4] in _MAGICS


def _holds_tiffs(folder: Path) -> bool:
    return bool(slice_files(folder))


FORMAT = Format(
    key="tiff",
    name="TIFF stack",
    suffixes=SUFFIXES,
    description="TIFF stack: a multi-page file, or a folder of 2-D slices in number order",
    read=read_tiff,
    options=("spacing",),
    magic=_is_tiff,
    claims_folder=_holds_tiffs,
)
