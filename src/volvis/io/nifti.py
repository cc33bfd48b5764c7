"""NIfTI-1/2 (``.nii``, ``.nii.gz``) via nibabel.

nibabel's array is indexed ``[x, y, z]``; it is transposed to ``[z, y, x]``. ``scl_slope`` and
``scl_inter`` are applied only when they are not the identity, so integer data keeps its type.
A 4-D image with one volume is squeezed; with several, the ``index`` option picks one. Where
the header sets a qform or sform, the affine's directions are recorded as
``metadata["patient_axes"]`` (``Volume.patient_axes``, turned from RAS to LPS).
"""

from __future__ import annotations

import gzip
import math
import warnings
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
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
    report,
    rescale_dtype,
)
from volvis.io.errors import VolumeReadError, VolumeReadWarning
from volvis.io.registry import Format, read_head
from volvis.model.volume import PATIENT_AXES


def read_nifti(path: Path, progress: Progress = None, *, index: int | None = None) -> Decoded:
    """Read a NIfTI image; ``index`` picks one volume of a 4-D series."""
    with _opened(path) as image:
        shape = tuple(int(s) for s in image.shape)
        dtype = np.dtype(image.get_data_dtype())
        check_memory(path, shape, dtype)
        _check_uncompressed_size(path, image, shape, dtype)
        volume_xyz = _select_volume(path, _unscaled(path, image), index)
        slope, intercept = _scaling(image)
        spacing, origin = _spacing(path, image), _origin(image)
        affine = np.asarray(image.affine).tolist()
        unit = _length_unit(image)
        patient_axes = _patient_axes(image)
    data = _rescaled(volume_xyz.T, slope, intercept)
    report(progress, 1.0)
    metadata: dict[str, Any] = {
        "nifti_dtype": dtype.name,
        "scl_slope": slope,
        "scl_inter": intercept,
        "affine": affine,
    }
    if unit is not None:
        metadata["spacing_unit"] = unit
    if patient_axes is not None:
        metadata[PATIENT_AXES] = patient_axes
    return Decoded(data=data, spacing=spacing, origin=origin, metadata=metadata)


#: RAS (NIfTI's world) to LPS (``Volume.patient_axes``): x and y change sign.
_RAS_TO_LPS = np.array([-1.0, -1.0, 1.0])


def _patient_axes(image) -> list[list[float]] | None:
    """Unit LPS directions of the x, y and z axes from the affine, when the header gives one
    (``sform_code`` or ``qform_code`` above 0: an affine of the pixdims alone says nothing)."""
    header = image.header
    if not any(int(header.get(code, 0)) > 0 for code in ("sform_code", "qform_code")):
        return None
    columns = np.asarray(image.affine, dtype=np.float64)[:3, :3].T * _RAS_TO_LPS
    lengths = np.linalg.norm(columns, axis=1)
    if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        return None
    return (columns / lengths[:, None]).tolist()


#: NIfTI's spatial units (``xyzt_units``, as nibabel names them) as volvis shows them.
_LENGTH_UNITS = {"mm": "mm", "meter": "m", "micron": "µm"}


def _length_unit(image) -> str | None:
    """The unit of the voxel sizes the header declares (None when it says "unknown")."""
    get_units = getattr(image.header, "get_xyzt_units", None)
    return _LENGTH_UNITS.get(get_units()[0]) if get_units is not None else None


def _rescaled(data: np.ndarray, slope: float, intercept: float) -> np.ndarray:
    """Apply the scaling unless it is the identity; whole-number scaling keeps int16."""
    if np.issubdtype(data.dtype, np.integer):
        target = rescale_dtype(slope, intercept, float(data.min()), float(data.max()))
    else:
        target = None if (slope, intercept) == (1.0, 0.0) else np.dtype(np.float32)
    return data if target is None else apply_rescale(data, slope, intercept, target)


@contextmanager
def _opened(path: Path) -> Iterator[Any]:
    """The image, its data readable until the block ends.

    A ``.nii``/``.nii.gz`` name goes through ``nibabel.load`` (memory-mapped where possible);
    a file recognised by its magic under another name is read from a stream.
    """
    import nibabel
    from nibabel.filebasedimages import ImageFileError
    from nibabel.spatialimages import HeaderDataError

    errors = (ImageFileError, HeaderDataError, ValueError, OSError, EOFError, zlib.error)
    if path.name.lower().endswith((".nii", ".nii.gz")):
        try:
            image = nibabel.load(str(path))
        except errors as exc:
            raise VolumeReadError(path, f"not a NIfTI image nibabel can read: {exc}") from exc
        yield image
        return
    kind = nibabel.Nifti2Image if _is_nifti2(read_head(path)) else nibabel.Nifti1Image
    with (gzip.open if _is_gzip(path) else open)(path, "rb") as stream:
        try:
            image = kind.from_stream(stream)
        except errors as exc:
            raise VolumeReadError(path, f"not a NIfTI image nibabel can read: {exc}") from exc
        yield image


def _check_uncompressed_size(path: Path, image: Any, shape: tuple, dtype: np.dtype) -> None:
    """For an uncompressed file, compare its size with the header before reading."""
    if _is_gzip(path):
        return
    offset = int(image.dataobj.offset) if hasattr(image.dataobj, "offset") else None
    if offset is None:
        return
    needed = math.prod(shape) * dtype.itemsize
    what = f"{format_dims(shape)} {dtype.name}"
    check_data_size(path, file_size(path) - offset, needed, what, exact=False)


def _unscaled(path: Path, image: Any) -> np.ndarray:
    """The stored values, without ``scl_slope``/``scl_inter``."""
    proxy = image.dataobj
    try:
        if hasattr(proxy, "get_unscaled"):
            return np.asanyarray(proxy.get_unscaled())
        return np.asanyarray(proxy)
    except (ValueError, OSError, EOFError, zlib.error) as exc:
        raise VolumeReadError(path, f"cannot read the NIfTI data: {exc}") from exc


def _select_volume(path: Path, raw: np.ndarray, index: int | None) -> np.ndarray:
    """The ``[x, y, z]`` volume: squeeze trailing axes of size 1, or pick ``index``."""
    if raw.ndim == 2:
        return raw[:, :, np.newaxis]
    if raw.ndim < 2:
        raise VolumeReadError(path, f"the image is {raw.ndim}-D; a 3-D volume is needed")
    extra = raw.shape[3:]
    count = math.prod(extra)
    if count == 1:
        return raw.reshape(raw.shape[:3])
    if index is None:
        raise VolumeReadError(
            path,
            f"the image holds {count} volumes (shape {format_dims(raw.shape)}); "
            f"pick one with the option index=0..{count - 1}",
        )
    if not 0 <= int(index) < count:
        raise VolumeReadError(path, f"index={index} is out of range 0..{count - 1}")
    return raw.reshape((*raw.shape[:3], count), order="F")[..., int(index)]


def _scaling(image: Any) -> tuple[float, float]:
    proxy = image.dataobj
    slope = float(np.asarray(getattr(proxy, "slope", 1.0)))
    intercept = float(np.asarray(getattr(proxy, "inter", 0.0)))
    if not math.isfinite(slope) or slope == 0:
        slope = 1.0
    if not math.isfinite(intercept):
        intercept = 0.0
    return slope, intercept


def _spacing(path: Path, image: Any) -> list[float]:
    zooms = [abs(float(z)) for z in image.header.get_zooms()[:3]]
    zooms += [1.0] * (3 - len(zooms))
    if not all(math.isfinite(z) and z > 0 for z in zooms):
        warnings.warn(
            f"{path}: the voxel sizes (pixdim) {zooms} are not all positive; using 1 instead",
            VolumeReadWarning,
            stacklevel=4,
        )
        zooms = [z if math.isfinite(z) and z > 0 else 1.0 for z in zooms]
    return zooms


def _origin(image: Any) -> list[float]:
    translation = np.asarray(image.affine, dtype=float)[:3, 3]
    return translation.tolist() if np.all(np.isfinite(translation)) else [0.0, 0.0, 0.0]


def _is_gzip(path: Path) -> bool:
    with open(path, "rb") as stream:
        return stream.read(2) == b"\x1f\x8b"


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
