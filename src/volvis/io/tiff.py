"""TIFF stacks via tifffile: a multi-page ``.tif``/``.tiff`` file, or a folder of 2-D TIFF slices.

Pages (or the files of a folder, in natural number order) are the z slices. Spacing comes from
the ``spacing`` option, else from ImageJ metadata (resolution tags and ``spacing``), else 1.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from volvis.io.common import (
    Decoded,
    Progress,
    check_memory,
    format_dims,
    grid_shape,
    report,
    shape_zyx,
    spacing_option,
)
from volvis.io.errors import VolumeReadError
from volvis.io.registry import Format

SUFFIXES = (".tif", ".tiff")
_MAGICS = (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+")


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


class _LoggedErrors(logging.Handler):
    """Collects what tifffile logs at warning level or above (it logs some damage and goes on)."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


@contextmanager
def _refuse_logged_damage(path: Path) -> Iterator[None]:
    """Turn damage that tifffile only logs (e.g. a broken page chain) into a VolumeReadError."""
    logger = logging.getLogger("tifffile")
    handler = _LoggedErrors()
    logger.addHandler(handler)
    try:
        yield
    finally:
        logger.removeHandler(handler)
    if handler.messages:
        raise VolumeReadError(path, f"the TIFF file is damaged: {handler.messages[0]}")


def _read_file(path: Path) -> tuple[np.ndarray, tuple[float, float, float]]:
    import tifffile

    try:
        with _refuse_logged_damage(path), tifffile.TiffFile(path) as tif:
            series = tif.series[0]
            shape = _volume_shape(path, series.shape, series.axes)
            check_memory(path, shape, series.dtype)
            data = series.asarray().reshape(shape)
            found_spacing = _imagej_spacing(tif)
    except VolumeReadError:
        raise
    except (tifffile.TiffFileError, ValueError, OSError, EOFError, IndexError) as exc:
        raise VolumeReadError(path, f"cannot read the TIFF file: {exc}") from exc
    return data, found_spacing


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
    import tifffile

    files = slice_files(folder)
    if not files:
        raise VolumeReadError(folder, "the folder holds no TIFF files")
    out: np.ndarray | None = None
    for index, file in enumerate(files):
        try:
            image = np.squeeze(tifffile.imread(file))
        except (tifffile.TiffFileError, ValueError, OSError, EOFError, IndexError) as exc:
            raise VolumeReadError(file, f"cannot read the TIFF slice: {exc}") from exc
        if out is None:
            if image.ndim != 2:
                raise VolumeReadError(file, f"a slice must be a 2-D grey image, not {image.shape}")
            check_memory(folder, (len(files), *image.shape), image.dtype)
            out = np.empty((len(files), *image.shape), dtype=image.dtype)
        if image.shape != out.shape[1:] or image.dtype != out.dtype:
            raise VolumeReadError(
                file,
                f"slice of {format_dims(image.shape[::-1])} {image.dtype}, but the first one is "
                f"{format_dims(out.shape[:0:-1])} {out.dtype}",
            )
        out[index] = image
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
