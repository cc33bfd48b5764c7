"""Checks and helpers shared by the readers: sizes, memory, chunked reads, final validation."""

from __future__ import annotations

import math
import mmap
import shutil
import tempfile
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from volvis.io.errors import DataOutsideFolder, VolumeReadError, VolumeReadWarning
from volvis.model import Volume
from volvis.model.memory import usable_memory_bytes
from volvis.model.pyramid import Pyramid
from volvis.model.volume import READER_OPTIONS, SOURCE_PATH, SUPPORTED_DTYPES

Progress = Callable[[float], None] | None

#: Bytes read per call while filling a large array, so progress can be reported.
CHUNK_BYTES = 16 * 2**20
#: A text header (AVS field, MetaImage, NRRD) must end within this many bytes of the start.
HEADER_LIMIT_BYTES = 2**20

#: Whether a header may name a data file outside its own folder (see :func:`data_file`);
#: set for one read by ``read_volume(..., allow_outside_folder=True)``.
OUTSIDE_FOLDER_ALLOWED: ContextVar[bool] = ContextVar("outside_folder_allowed", default=False)
#: Whether uncompressed voxels stored contiguously in a file (raw, MetaImage, AVS field, .npy,
#: TIFF)
#: are mapped from the file instead of read into memory, so a volume larger than memory can be
#: streamed through (``volvis convert``); set by :func:`mapped_reads`.
MAPPED_READS: ContextVar[bool] = ContextVar("mapped_reads", default=False)

_INT16 = np.iinfo(np.int16)


@dataclass
class Decoded:
    """What a reader hands back: voxels ``[z, y, x]`` and their geometry, not yet validated."""

    data: np.ndarray
    spacing: Sequence[float] = (1.0, 1.0, 1.0)
    origin: Sequence[float] = (0.0, 0.0, 0.0)
    metadata: dict[str, Any] = field(default_factory=dict)
    chosen_options: dict[str, Any] = field(default_factory=dict)
    """Reader options that pin what the reader chose by itself (the OME-Zarr level the memory
    budget picked): recorded with the options given, so a scene opens the same voxels on any
    machine."""
    pyramid: Pyramid | None = None
    """The multiresolution store ``data`` is one level of (``Volume.pyramid``)."""
    pyramid_level: int = 0


def report(progress: Progress, fraction: float) -> None:
    """Call ``progress(fraction)`` when a callback was given."""
    if progress is not None:
        progress(min(1.0, max(0.0, float(fraction))))


def format_bytes(count: int) -> str:
    """``count`` bytes in a short human form, e.g. ``"2.0 GiB"``."""
    value, unit = float(count), "B"
    for bigger in ("KiB", "MiB", "GiB", "TiB", "PiB"):
        if value < 1024:
            break
        value, unit = value / 1024, bigger
    return f"{count} B" if unit == "B" else f"{value:.1f} {unit}"


def format_dims(sizes: Sequence[int]) -> str:
    """Sizes joined with ``×``, e.g. ``"256×256×180"``."""
    return "×".join(str(int(s)) for s in sizes)


@contextmanager
def mapped_reads() -> Iterator[None]:
    """Within the block, reads map uncompressed contiguous voxels from their file (see
    :data:`MAPPED_READS`): nothing is allocated for them, and no memory check refuses them."""
    token = MAPPED_READS.set(True)
    try:
        yield
    finally:
        MAPPED_READS.reset(token)


def release_pages(data: np.ndarray, z_stop: int | None = None) -> None:
    """Let go of the pages of slices ``0 .. z_stop − 1`` (all: None) of voxels mapped from their
    file (:func:`mapped_reads`; the file keeps them), so that a pass over a volume larger than
    memory leaves the process's resident memory flat; nothing for other arrays."""
    mapped: Any = data
    while mapped is not None and not isinstance(mapped, np.memmap):
        mapped = getattr(mapped, "base", None)
    region = getattr(mapped, "_mmap", None)
    if region is None or not hasattr(region, "madvise"):
        return
    start = mapped.offset % mmap.ALLOCATIONGRANULARITY  # where the voxels begin in the mapping
    slices = len(data) if z_stop is None else z_stop
    end = start + slices * (data.nbytes // max(len(data), 1))
    length = end - end % mmap.PAGESIZE
    if length > 0:
        region.madvise(mmap.MADV_DONTNEED, 0, length)


def stack_array(path: Path, shape: Sequence[int], dtype: np.dtype | str) -> np.ndarray:
    """The array a reader fills slice by slice (a DICOM or TIFF series, a compressed TIFF):
    in memory when it fits what is free now; within :func:`mapped_reads` (``volvis convert``),
    otherwise, a mapping of an unnamed temporary file, whose slices the reader lets go of once
    filled (:func:`release_pages`), so that a series larger than memory streams through.

    Raises
    ------
    VolumeReadError
        It fits neither memory nor (converting) the temporary folder's free disk.
    """
    needed = math.prod(int(s) for s in shape) * np.dtype(dtype).itemsize
    usable = usable_memory_bytes()
    if not MAPPED_READS.get() or usable is None or needed <= usable:
        check_memory(path, shape, dtype)
        return np.empty(tuple(shape), dtype=dtype)
    folder = tempfile.gettempdir()
    free = shutil.disk_usage(folder).free
    if needed > free:
        raise VolumeReadError(
            path,
            f"dims {format_dims(shape)} of {np.dtype(dtype).name} need {format_bytes(needed)} "
            f"of disk in {folder} to convert, more than its {format_bytes(free)} free "
            "(TMPDIR names another folder)",
        )
    with tempfile.TemporaryFile(dir=folder) as spool:  # the mapping keeps it until unmapped
        return np.memmap(spool, dtype=dtype, mode="w+", shape=tuple(shape))


def check_memory(
    path: Path, shape: Sequence[int], dtype: np.dtype | str, *, mappable: bool = False
) -> int:
    """Refuse, before allocating, an array that would not fit in the memory available now
    (unless the read is ``mappable`` within :func:`mapped_reads`: uncompressed, contiguous and
    in the machine's byte order, so that nothing is allocated for it).

    Returns
    -------
    int
        The number of bytes the array needs.
    """
    itemsize = np.dtype(dtype).itemsize
    needed = math.prod(int(s) for s in shape) * itemsize
    usable = usable_memory_bytes()
    if mappable and MAPPED_READS.get():
        return needed
    if usable is not None and needed > usable:
        advice = (
            "; `volvis convert` streams it into an OME-Zarr pyramid, which opens at any size"
            if mappable
            else ""
        )
        raise VolumeReadError(
            path,
            f"dims {format_dims(shape)} of {np.dtype(dtype).name} need {format_bytes(needed)}, "
            f"more than the {format_bytes(usable)} of memory free for it now{advice}",
        )
    return needed


def grid_shape(path: Path, sizes_xyz: Sequence[int], what: str = "the data") -> tuple[int, ...]:
    """Pick the (up to) three spatial axes of a grid and return their indices.

    ``sizes_xyz`` lists the axis sizes fastest first (x, y, z, ...). Axes of size 1 are dropped
    from the fast end (a single channel) and from the slow end (a single time point) until three
    remain. Two axes are accepted as one slice of depth 1.

    Returns
    -------
    tuple of int
        Indices into ``sizes_xyz`` of the kept axes, fastest first (two or three of them).
    """
    sizes = [int(s) for s in sizes_xyz]
    if any(s < 1 for s in sizes):
        raise VolumeReadError(path, f"{what} has an axis of size 0 or less: {format_dims(sizes)}")
    first, stop = 0, len(sizes)
    while stop - first > 3 and sizes[first] == 1:
        first += 1
    while stop - first > 3 and sizes[stop - 1] == 1:
        stop -= 1
    count = stop - first
    if count > 3 or count < 2:
        raise VolumeReadError(
            path,
            f"{what} is {len(sizes)}-D (sizes {format_dims(sizes)}, fastest first); "
            "only a scalar 3-D volume (or one 2-D slice) can be shown",
        )
    return tuple(range(first, stop))


def shape_zyx(sizes_xyz: Sequence[int], axes: Sequence[int]) -> tuple[int, int, int]:
    """NumPy shape ``(nz, ny, nx)`` of the kept ``axes``; a 2-D grid gets depth 1."""
    kept = [int(sizes_xyz[a]) for a in axes]
    if len(kept) == 2:
        kept.append(1)
    return (kept[2], kept[1], kept[0])


def pick_per_axis(values: Sequence[float], axes: Sequence[int], default: float) -> list[float]:
    """Per-axis values of the kept ``axes`` (x, y, z); ``default`` for the z of a slice."""
    picked = [float(values[a]) for a in axes]
    while len(picked) < 3:
        picked.append(default)
    return picked


def data_file(header_path: Path, name: str, what: str = "data file") -> Path:
    """Resolve a data file named in a header (relative to the header's folder); it must exist.

    The file must lie in the header's folder or below it, symbolic links resolved, unless
    :data:`OUTSIDE_FOLDER_ALLOWED` is set: a downloaded header must not make volvis read any
    file on the machine. The refusal says nothing about the file named (not even whether it
    exists).
    """
    folder = header_path.parent
    candidate = Path(name)
    if not candidate.is_absolute():
        candidate = folder / candidate
    if not OUTSIDE_FOLDER_ALLOWED.get() and not _inside(candidate, folder):
        raise DataOutsideFolder(
            header_path,
            f"the {what} '{name}' lies outside the header's folder; it is read only when "
            "allowed explicitly (--allow-outside-folder, read_volume(..., "
            "allow_outside_folder=True))",
        )
    if not candidate.is_file():
        raise VolumeReadError(
            header_path, f"the {what} '{name}' does not exist (looked for {candidate})"
        )
    return candidate


def _inside(candidate: Path, folder: Path) -> bool:
    """Whether ``candidate`` (symbolic links resolved) lies in ``folder`` or below it."""
    try:
        return candidate.resolve().is_relative_to(folder.resolve())
    except (OSError, RuntimeError, ValueError):  # a link loop, a name the system refuses
        return False


def read_start(path: Path, limit: int, *, empty_ok: bool = False) -> bytes:
    """The first ``limit`` bytes of a file; unreadable (or empty, unless ``empty_ok``): an error."""
    try:
        with open(path, "rb") as stream:
            head = stream.read(limit)
    except OSError as exc:
        raise VolumeReadError(path, f"cannot read the file: {exc.strerror or exc}") from exc
    if not head and not empty_ok:
        raise VolumeReadError(path, "the file is empty")
    return head


def file_size(path: Path) -> int:
    """Size of a file in bytes, as a VolumeReadError when it cannot be read."""
    try:
        return path.stat().st_size
    except OSError as exc:
        raise VolumeReadError(path, f"cannot read the file: {exc.strerror or exc}") from exc


def check_data_size(
    path: Path, available: int, needed: int, what: str, *, exact: bool = True
) -> None:
    """Compare the bytes a file holds with the bytes its header asks for.

    Parameters
    ----------
    available
        Bytes the file holds where the data should be.
    needed
        Bytes the header's dims and type need.
    what
        Description of the data, e.g. ``"256×256×180 uint8"``.
    exact
        Whether extra bytes are a mismatch too (False where a trailer may follow).
    """
    if available < needed:
        raise VolumeReadError(
            path,
            f"truncated: {what} needs {needed:,} bytes of data, but the file holds only "
            f"{max(available, 0):,}",
        )
    if exact and available > needed:
        raise VolumeReadError(
            path,
            f"size mismatch: {what} needs {needed:,} bytes of data, but the file holds "
            f"{available:,}",
        )


def read_into(
    path: Path,
    stream: BinaryIO,
    dtype: np.dtype | str,
    shape: Sequence[int],
    progress: Progress = None,
) -> np.ndarray:
    """Read exactly one array of ``shape`` from ``stream`` in chunks, reporting progress."""
    check_memory(path, shape, dtype)
    out = np.empty(tuple(int(s) for s in shape), dtype=dtype)
    buffer = memoryview(out.reshape(-1).view(np.uint8))
    total, done = len(buffer), 0
    while done < total:
        count = stream.readinto(buffer[done : done + CHUNK_BYTES])
        if not count:
            raise VolumeReadError(
                path, f"truncated: the data ends after {done:,} of {total:,} bytes"
            )
        done += count
        report(progress, done / total)
    return out


def read_block(
    path: Path,
    start: int,
    dtype: np.dtype,
    shape: Sequence[int],
    progress: Progress = None,
    *,
    exact: bool = True,
    what: str | None = None,
) -> np.ndarray:
    """Read the array of ``shape`` stored at byte ``start`` after checking the file holds it.

    Within :func:`mapped_reads` the array is mapped from the file (read-only), not read.

    Parameters
    ----------
    exact
        Whether bytes after the array are a size mismatch too (False where a trailer may follow).
    what
        Description of the data for messages; default dims (x first) and type, ``"4×3×2 uint8"``.
    """
    needed = math.prod(int(s) for s in shape) * dtype.itemsize
    if what is None:
        what = f"{format_dims(tuple(shape)[::-1])} {dtype.name}"
    check_data_size(path, file_size(path) - start, needed, what, exact=exact)
    if MAPPED_READS.get() and dtype.isnative:
        report(progress, 1.0)
        return np.memmap(path, dtype=dtype, mode="r", offset=start, shape=tuple(shape))
    with open(path, "rb") as stream:
        stream.seek(start)
        return read_into(path, stream, dtype, shape, progress)


def rescale_dtype(slope: float, intercept: float, low: float, high: float) -> np.dtype | None:
    """Type of ``value * slope + intercept`` for stored values in [low, high]; None if identity.

    int16 when slope and intercept are whole numbers and every result fits, float32 otherwise.
    """
    if slope == 1 and intercept == 0:
        return None
    if float(slope).is_integer() and float(intercept).is_integer():
        ends = (low * slope + intercept, high * slope + intercept)
        if _INT16.min <= min(ends) and max(ends) <= _INT16.max:
            return np.dtype(np.int16)
    return np.dtype(np.float32)


def apply_rescale(raw: np.ndarray, slope: float, intercept: float, dtype: np.dtype) -> np.ndarray:
    """``raw * slope + intercept`` as ``dtype`` (from :func:`rescale_dtype`)."""
    if np.issubdtype(dtype, np.integer):
        # Integer arithmetic wraps modulo 2**16; the result is exact because it fits (see above).
        out = raw.astype(dtype)
        out *= dtype.type(slope)
        out += dtype.type(intercept)
        return out
    out = raw.astype(np.float32)
    out *= np.float32(slope)
    out += np.float32(intercept)
    return out


def parse_triple(path: Path, value: Any, option: str, *, positive: bool) -> tuple[float, ...]:
    """A three-number option such as ``spacing=(x, y, z)`` (a string ``"1,1,2"`` works too)."""
    if isinstance(value, str):
        value = value.replace("x", ",").replace("×", ",").split(",")
    try:
        numbers = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise VolumeReadError(path, f"option {option}={value!r} is not three numbers") from None
    if len(numbers) != 3 or not all(math.isfinite(n) for n in numbers):
        raise VolumeReadError(path, f"option {option}={value!r} is not three finite numbers")
    if positive and min(numbers) <= 0:
        raise VolumeReadError(path, f"option {option}={value!r} must be three positive numbers")
    return numbers


def finite_numbers(path: Path, label: str, text: str, count: int) -> list[float]:
    """The first ``count`` whitespace-separated numbers of a header value ``text``.

    ``label`` shows the setting in messages as its header writes it, e.g. ``"min_ext='0 0'"``.
    """
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        raise VolumeReadError(path, f"{label} is not a list of numbers") from None
    if len(values) < count or not all(math.isfinite(v) for v in values[:count]):
        raise VolumeReadError(path, f"{label} needs {count} finite numbers")
    return values[:count]


def spacing_option(
    path: Path, value: Any, default: Sequence[float] = (1.0, 1.0, 1.0)
) -> list[float]:
    """The ``spacing=(x, y, z)`` option when given (not None), else ``default``."""
    if value is None:
        return list(default)
    return list(parse_triple(path, value, "spacing", positive=True))


def _storable(path: Path, data: np.ndarray) -> np.ndarray:
    """Convert voxels to a dtype :class:`~volvis.model.Volume` holds (only when needed)."""
    native = data.dtype.newbyteorder("=")
    if native in SUPPORTED_DTYPES:
        return data
    if data.dtype.kind == "b":
        return data.astype(np.uint8)
    if data.dtype.kind == "f" and data.dtype.itemsize < 4:
        return data.astype(np.float32)
    if data.dtype.kind in "iu":
        low, high = int(data.min()), int(data.max())
        for candidate in (np.int32, np.uint32):
            info = np.iinfo(candidate)
            if info.min <= low and high <= info.max:
                return data.astype(candidate)
        warnings.warn(
            f"{path}: values {low}..{high} do not fit 32 bits; stored as float64",
            VolumeReadWarning,
            stacklevel=4,
        )
        return data.astype(np.float64)
    raise VolumeReadError(path, f"voxel type {data.dtype} is not a real scalar type")


def _check_values(path: Path, data: np.ndarray) -> None:
    """Refuse NaN or infinite values and constant volumes (nothing could be seen)."""
    low, high = _extremes(data)
    if data.dtype.kind == "f" and not (np.isfinite(low) and np.isfinite(high)):
        raise VolumeReadError(
            path, "the data holds NaN or infinite values, which cannot be rendered"
        )
    if low == high:
        value = low.item()
        raise VolumeReadError(
            path,
            f"every voxel has the same value ({value:g}): a constant volume shows nothing",
        )


#: Slices of a mapped volume looked at at a time when its extremes are found.
_SLAB_BYTES = 64 * 2**20


def _extremes(data: np.ndarray) -> tuple[Any, Any]:
    """The smallest and largest voxel; a mapped volume slab by slab, each slab's pages let go
    after it (:func:`release_pages`)."""
    if not MAPPED_READS.get() or data.ndim != 3 or data.size == 0:
        return data.min(), data.max()
    step = max(1, _SLAB_BYTES // max(data[0].nbytes, 1))
    lows, highs = [], []
    for start in range(0, len(data), step):
        slab = data[start : start + step]
        lows.append(slab.min())
        highs.append(slab.max())
        release_pages(data, start + len(slab))
    return min(lows), max(highs)


def finish(
    path: Path, decoded: Decoded, format_name: str, options: Mapping[str, Any] | None = None
) -> Volume:
    """Validate a reader's result and build the :class:`~volvis.model.Volume`, with the file
    and the reader ``options`` it was read with (and those the reader chose:
    ``Decoded.chosen_options``) in its metadata, so a scene can name it."""
    data = _storable(path, decoded.data)
    if data.ndim != 3:
        raise VolumeReadError(path, f"the data has shape {data.shape}, not 3-D")
    _check_values(path, data)
    spacing = tuple(float(s) for s in decoded.spacing)
    if len(spacing) != 3 or not all(math.isfinite(s) and s > 0 for s in spacing):
        raise VolumeReadError(path, f"voxel spacing {spacing} is not three positive numbers")
    metadata = {**decoded.metadata, "format": format_name, SOURCE_PATH: str(path)}
    recorded = {**(options or {}), **decoded.chosen_options}
    if recorded:
        metadata[READER_OPTIONS] = recorded
    try:
        return Volume(
            data=data,
            spacing=spacing,
            origin=tuple(float(o) for o in decoded.origin),
            name=path.name,
            metadata=metadata,
            pyramid=decoded.pyramid,
            pyramid_level=decoded.pyramid_level,
        )
    except ValueError as exc:
        raise VolumeReadError(path, str(exc)) from exc
