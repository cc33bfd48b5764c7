"""NIfTI-1/2 (``.nii``, ``.nii.gz``) via nibabel.

The header is parsed first, by nibabel, from the file's first bytes (inflated when gzip); its
dims and type are checked against the memory available now and, uncompressed, against the file
size before any voxel is read. A gzip file is inflated streaming with a hard cap
(:func:`volvis.io.inflate.inflate`): only the volume asked for, and when that is the file's last
one, a byte more than the header declares is refused (a gzip bomb behind a small header costs
nothing). An uncompressed file is memory-mapped by nibabel.

nibabel's array is indexed ``[x, y, z]``; it is transposed to ``[z, y, x]``. ``scl_slope`` and
``scl_inter`` are applied only when they are not the identity, so integer data keeps its type.
A 4-D image with one volume is squeezed; with several, the ``index`` option picks one. Where
the header sets a qform or sform, the affine's directions are recorded as
``metadata["patient_axes"]`` (``Volume.patient_axes``, turned from RAS to LPS). What nibabel
logs about a header it repairs is reported as a VolumeReadWarning.
"""

from __future__ import annotations

import gzip
import math
import warnings
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from volvis.io.common import (
    Decoded,
    Progress,
    apply_rescale,
    check_data_size,
    check_memory,
    file_size,
    format_dims,
    read_start,
    report,
    rescale_dtype,
)
from volvis.io.errors import VolumeReadError, VolumeReadWarning
from volvis.io.inflate import inflate
from volvis.io.library_notes import caught_notes
from volvis.io.registry import Format, read_head
from volvis.model.volume import PATIENT_AXES

#: Bytes at the start of the (inflated) file that hold the header: NIfTI-2's 540 or NIfTI-1's 348.
_HEADER_BYTES = 540
#: The logger nibabel reports header repairs on.
_NIBABEL_LOGGER = "nibabel.global"


def read_nifti(path: Path, progress: Progress = None, *, index: int | None = None) -> Decoded:
    """Read a NIfTI image; ``index`` picks one volume of a 4-D series."""
    try:
        return _read(path, progress, index)
    except VolumeReadError:
        raise
    except (KeyError, IndexError, TypeError, ValueError, OverflowError) as exc:
        # nibabel decodes header fields when they are asked for: a field out of its range
        # (an unknown unit code, an infinite vox_offset) surfaces from whichever was read
        raise VolumeReadError(path, f"a NIfTI header field is malformed: {exc!r}") from exc


def _read(path: Path, progress: Progress, index: int | None) -> Decoded:
    compressed = _is_gzip(path)
    with caught_notes(_NIBABEL_LOGGER) as notes:
        header = _header(path, compressed)
        sizes_xyz = _sizes(path, header)
        dtype = np.dtype(header.get_data_dtype())
        shape_xyz, picked, count = _volume_slot(path, sizes_xyz, index)
        if compressed:
            volume_xyz = _inflated_volume(path, header, dtype, shape_xyz, picked, count, progress)
        else:
            volume_xyz = _mapped_volume(path, header, dtype, sizes_xyz, shape_xyz, picked)
    for message in notes.messages:
        warnings.warn(f"{path}: nibabel: {message}", VolumeReadWarning, stacklevel=4)
    slope, intercept = _scaling(header)
    data = _rescaled(volume_xyz.T, slope, intercept)
    report(progress, 1.0)
    affine = np.asarray(header.get_best_affine(), dtype=np.float64)
    metadata: dict[str, Any] = {
        "nifti_dtype": dtype.name,
        "scl_slope": slope,
        "scl_inter": intercept,
        "affine": affine.tolist(),
    }
    unit = _LENGTH_UNITS.get(header.get_xyzt_units()[0])
    if unit is not None:
        metadata["spacing_unit"] = unit
    patient_axes = _patient_axes(header, affine)
    if patient_axes is not None:
        metadata[PATIENT_AXES] = patient_axes
    return Decoded(
        data=data, spacing=_spacing(path, header), origin=_origin(affine), metadata=metadata
    )


def _header(path: Path, compressed: bool) -> Any:
    """The nibabel header parsed from the file's first bytes (no extension, no voxel read)."""
    from nibabel import Nifti1Header, Nifti2Header
    from nibabel.spatialimages import HeaderDataError

    head = _inflated_start(path) if compressed else read_start(path, _HEADER_BYTES)
    kind = Nifti2Header if _is_nifti2(head) else Nifti1Header
    size = kind.template_dtype.itemsize
    if len(head) < size:
        raise VolumeReadError(
            path, f"truncated: the {size}-byte NIfTI header ends after {len(head)} bytes"
        )
    try:
        return kind(binaryblock=head[:size])
    except (HeaderDataError, ValueError) as exc:
        raise VolumeReadError(path, f"not a NIfTI image nibabel can read: {exc}") from exc


def _inflated_start(path: Path) -> bytes:
    """The first :data:`_HEADER_BYTES` of a gzip file, inflated (no more than that)."""
    try:
        with gzip.open(path, "rb") as stream:
            return stream.read(_HEADER_BYTES)
    except (OSError, EOFError, zlib.error) as exc:
        raise VolumeReadError(path, f"the gzip data is corrupt: {exc}") from exc


def _sizes(path: Path, header: Any) -> tuple[int, ...]:
    """The header's dims (x, y, z, then time and more), each at least 1."""
    sizes = tuple(int(s) for s in header.get_data_shape())
    if len(sizes) < 2:
        raise VolumeReadError(path, f"the image is {len(sizes)}-D; a 3-D volume is needed")
    if min(sizes) < 1:
        raise VolumeReadError(
            path, f"the header's dims {format_dims(sizes)} include a size below 1"
        )
    return sizes


def _volume_slot(
    path: Path, sizes_xyz: tuple[int, ...], index: int | None
) -> tuple[tuple[int, int, int], int, int]:
    """The ``[x, y, z]`` shape of one volume, which volume to read and how many there are.

    A 2-D image is one slice of depth 1; trailing dims of size 1 are squeezed; of a series of
    several volumes, ``index`` picks one.
    """
    x, y, z = (*sizes_xyz, 1)[:3]
    count = math.prod(sizes_xyz[3:])
    if count == 1:
        return (x, y, z), 0, 1
    if index is None:
        raise VolumeReadError(
            path,
            f"the image holds {count} volumes (shape {format_dims(sizes_xyz)}); "
            f"pick one with the option index=0..{count - 1} (--index N)",
        )
    if not 0 <= int(index) < count:
        raise VolumeReadError(path, f"index={index} is out of range 0..{count - 1}")
    return (x, y, z), int(index), count


def _data_offset(path: Path, header: Any) -> int:
    """Where the voxels start (``vox_offset``); it must lie after the header."""
    size = header.template_dtype.itemsize
    try:
        offset = int(header.get_data_offset())
    except (ValueError, OverflowError):
        offset = -1
    if offset < size:
        raise VolumeReadError(
            path, f"vox_offset {header['vox_offset']} lies inside the {size}-byte header"
        )
    return offset


def _inflated_volume(
    path: Path,
    header: Any,
    dtype: np.dtype,
    shape_xyz: tuple[int, int, int],
    picked: int,
    count: int,
    progress: Progress,
) -> np.ndarray:
    """Volume ``picked`` of a gzip file, inflated with a hard cap at its declared size.

    Reading the last volume, anything inflating beyond the declared image is refused; of an
    earlier one, inflating stops where it ends.
    """
    volume_bytes = math.prod(shape_xyz) * dtype.itemsize
    with open(path, "rb") as stream:
        data = inflate(
            path,
            stream,
            "gzip",
            volume_bytes,
            packed_bytes=file_size(path),
            skip_bytes=_data_offset(path, header) + picked * volume_bytes,
            exact=picked == count - 1,
            progress=progress,
        )
    return data.view(dtype).reshape(shape_xyz, order="F")


def _mapped_volume(
    path: Path,
    header: Any,
    dtype: np.dtype,
    sizes_xyz: tuple[int, ...],
    shape_xyz: tuple[int, int, int],
    picked: int,
) -> np.ndarray:
    """Volume ``picked`` of an uncompressed file, memory-mapped once the sizes are checked."""
    check_memory(path, shape_xyz, dtype)
    offset = _data_offset(path, header)
    needed = math.prod(sizes_xyz) * dtype.itemsize
    what = f"{format_dims(sizes_xyz)} {dtype.name}"
    check_data_size(path, file_size(path) - offset, needed, what, exact=False)
    raw = _stored_values(path)
    return raw.reshape((*shape_xyz, -1), order="F")[..., picked]


def _stored_values(path: Path) -> np.ndarray:
    """The stored values of an uncompressed file, as nibabel reads them (without scaling).

    A ``.nii`` name goes through ``nibabel.load`` (memory-mapped); a file recognised by its
    magic under another name is read from a stream.
    """
    import nibabel
    from nibabel.filebasedimages import ImageFileError
    from nibabel.spatialimages import HeaderDataError

    errors = (ImageFileError, HeaderDataError, ValueError, OSError, EOFError)
    try:
        if path.name.lower().endswith(".nii"):
            return _unscaled(path, nibabel.load(str(path)))
        kind = nibabel.Nifti2Image if _is_nifti2(read_head(path)) else nibabel.Nifti1Image
        with open(path, "rb") as stream:
            return _unscaled(path, kind.from_stream(stream))
    except VolumeReadError:
        raise
    except errors as exc:
        raise VolumeReadError(path, f"not a NIfTI image nibabel can read: {exc}") from exc


def _unscaled(path: Path, image: Any) -> np.ndarray:
    """The stored values, without ``scl_slope``/``scl_inter``."""
    proxy = image.dataobj
    try:
        if hasattr(proxy, "get_unscaled"):
            return np.asanyarray(proxy.get_unscaled())
        return np.asanyarray(proxy)
    except (ValueError, OSError, EOFError) as exc:
        raise VolumeReadError(path, f"cannot read the NIfTI data: {exc}") from exc


#: RAS (NIfTI's world) to LPS (``Volume.patient_axes``): x and y change sign.
_RAS_TO_LPS = np.array([-1.0, -1.0, 1.0])


def _patient_axes(header: Any, affine: np.ndarray) -> list[list[float]] | None:
    """Unit LPS directions of the x, y and z axes from the affine, when the header gives one
    (``sform_code`` or ``qform_code`` above 0: an affine of the pixdims alone says nothing)."""
    if not any(int(header[code]) > 0 for code in ("sform_code", "qform_code")):
        return None
    columns = affine[:3, :3].T * _RAS_TO_LPS
    lengths = np.linalg.norm(columns, axis=1)
    if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        return None
    return (columns / lengths[:, None]).tolist()


#: NIfTI's spatial units (``xyzt_units``, as nibabel names them) as volvis shows them.
_LENGTH_UNITS = {"mm": "mm", "meter": "m", "micron": "µm"}


def _rescaled(data: np.ndarray, slope: float, intercept: float) -> np.ndarray:
    """Apply the scaling unless it is the identity; whole-number scaling keeps int16."""
    if np.issubdtype(data.dtype, np.integer):
        target = rescale_dtype(slope, intercept, float(data.min()), float(data.max()))
    else:
        target = None if (slope, intercept) == (1.0, 0.0) else np.dtype(np.float32)
    return data if target is None else apply_rescale(data, slope, intercept, target)


def _scaling(header: Any) -> tuple[float, float]:
    """``scl_slope`` and ``scl_inter``; a slope of 0 or not finite means no scaling at all."""
    slope, intercept = float(header["scl_slope"]), float(header["scl_inter"])
    if not math.isfinite(slope) or slope == 0:
        return 1.0, 0.0
    return slope, intercept if math.isfinite(intercept) else 0.0


def _spacing(path: Path, header: Any) -> list[float]:
    zooms = [abs(float(z)) for z in header.get_zooms()[:3]]
    zooms += [1.0] * (3 - len(zooms))
    if not all(math.isfinite(z) and z > 0 for z in zooms):
        warnings.warn(
            f"{path}: the voxel sizes (pixdim) {zooms} are not all positive; using 1 instead",
            VolumeReadWarning,
            stacklevel=4,
        )
        zooms = [z if math.isfinite(z) and z > 0 else 1.0 for z in zooms]
    return zooms


def _origin(affine: np.ndarray) -> list[float]:
    translation = affine[:3, 3]
    return translation.tolist() if np.all(np.isfinite(translation)) else [0.0, 0.0, 0.0]


def _is_gzip(path: Path) -> bool:
    return read_start(path, 2, empty_ok=True) == b"\x1f\x8b"


def _is_nifti2(head: bytes) -> bool:
    return head[4:12] == b"n+2\x00\r\n\x1a\n"


def _is_nifti(head: bytes) -> bool:
    return head[344:348] in (b"n+1\x00", b"ni1\x00") or _is_nifti2(head)


FORMAT = Format(
    key="nifti",
    name="NIfTI",
    suffixes=(".nii", ".nii.gz"),
    description="NIfTI-1/2 image, plain or gzip-compressed (one volume of a 4-D series)",
    read=read_nifti,
    options=("index",),
    magic=_is_nifti,
)
