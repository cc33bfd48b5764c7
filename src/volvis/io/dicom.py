"""DICOM series (a folder of slice files, or one file of it) via pydicom.

Every file of one series is read: the series of the file given, the ``series`` option's UID, or
else the largest series in the folder. Slices are sorted by ImagePositionPatient projected on the
slice normal (InstanceNumber where positions are missing); RescaleSlope/Intercept are applied
(int16 where every result fits, float32 otherwise). Spacing comes from PixelSpacing and the
distance between slice positions. One multi-frame file is read frame by frame as stored. A
series sorted by position records where its axes point in the patient (ImageOrientationPatient
and the slice normal) as ``metadata["patient_axes"]`` (``Volume.patient_axes``).
"""

from __future__ import annotations

import math
import warnings
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from volvis.io.common import (
    Decoded,
    Progress,
    apply_rescale,
    check_memory,
    format_dims,
    report,
    rescale_dtype,
)
from volvis.io.errors import VolumeReadError, VolumeReadWarning
from volvis.io.registry import Format
from volvis.model.volume import PATIENT_AXES

_PREAMBLE_BYTES = 128
_MAGIC = b"DICM"
#: Share of the progress bar spent reading headers (the rest goes to pixel data).
_HEADER_SHARE = 0.2
#: Relative spread of slice distances beyond which the spacing is reported as uneven.
_UNEVEN = 0.01


@dataclass
class _Slice:
    path: Path
    dataset: Any
    position: float | None = None


def read_dicom(path: Path, progress: Progress = None, *, series: str | None = None) -> Decoded:
    """Read one DICOM series from a folder, or the series a given file belongs to."""
    folder = path if path.is_dir() else path.parent
    if not path.is_dir() and series is None:
        series = str(_dataset(path, required=True).get("SeriesInstanceUID", ""))
    slices = _series(folder, _scan(folder, progress), series)
    first = slices[0].dataset
    _check_pixels(path, slices)
    frames = int(first.get("NumberOfFrames", 1) or 1)
    if len(slices) == 1 and frames > 1:
        return _read_multiframe(slices[0], progress)
    spacing_z, origin = _sort(folder, slices)
    data = _read_pixels(folder, slices, progress)
    row_mm, col_mm = _pixel_spacing(first)
    metadata = _metadata(first, len(slices))
    axes = _orientation(first)
    if axes is not None and slices[0].position is not None:
        metadata[PATIENT_AXES] = [axis.tolist() for axis in axes]  # z: along the slice normal
    return Decoded(data=data, spacing=(col_mm, row_mm, spacing_z), origin=origin, metadata=metadata)


def _dataset(path: Path, *, required: bool = False) -> Any:
    """A file's data set with the pixel data left on disk; None when it is not DICOM."""
    import pydicom
    from pydicom.errors import InvalidDicomError

    try:
        return pydicom.dcmread(path, defer_size="4 KB")
    except InvalidDicomError as exc:
        if required:
            raise VolumeReadError(path, f"not a DICOM file: {exc}") from exc
        return None
    except (OSError, EOFError, ValueError, KeyError, TypeError) as exc:
        raise VolumeReadError(path, f"cannot read the DICOM file: {exc}") from exc


def _scan(folder: Path, progress: Progress) -> list[_Slice]:
    """The image files of a folder (files that are not DICOM images are skipped)."""
    try:
        files = sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith("."))
    except OSError as exc:
        raise VolumeReadError(folder, f"cannot list the folder: {exc.strerror or exc}") from exc
    found = []
    for number, file in enumerate(files, start=1):
        dataset = _dataset(file)
        if dataset is not None:
            found.append(_Slice(file, dataset))
        report(progress, _HEADER_SHARE * number / len(files))
    if not any(_is_image(s.dataset) for s in found):
        raise VolumeReadError(folder, "the folder holds no DICOM image files")
    return found


def _is_image(dataset: Any) -> bool:
    return "PixelData" in dataset and "Rows" in dataset and "Columns" in dataset


def _series(folder: Path, slices: list[_Slice], wanted: str | None) -> list[_Slice]:
    """The slices of the wanted series, or of the largest one (with a warning if several)."""
    counts = Counter(
        str(s.dataset.get("SeriesInstanceUID", "")) for s in slices if _is_image(s.dataset)
    )
    if wanted is None:
        wanted = counts.most_common(1)[0][0]
        if len(counts) > 1:
            warnings.warn(
                f"{folder}: the folder holds {len(counts)} series; reading the largest "
                f"({counts[wanted]} images, SeriesInstanceUID {wanted}); pass series=UID "
                "for another",
                VolumeReadWarning,
                stacklevel=4,
            )
    elif wanted not in counts:
        raise VolumeReadError(folder, f"no images of series {wanted!r} in the folder")
    chosen = [
        s
        for s in slices
        if _is_image(s.dataset) and str(s.dataset.get("SeriesInstanceUID", "")) == wanted
    ]
    _refuse_broken(slices, chosen)
    return chosen


def _refuse_broken(slices: list[_Slice], chosen: list[_Slice]) -> None:
    """A file of the series' kind (SOP class) without a complete image is a broken slice."""
    kinds = {str(s.dataset.get("SOPClassUID", "")) for s in chosen}
    for s in slices:
        if not _is_image(s.dataset) and str(s.dataset.get("SOPClassUID", "?")) in kinds:
            raise VolumeReadError(
                s.path, "this image file has an incomplete header or no pixels (is it truncated?)"
            )


def _check_pixels(path: Path, slices: list[_Slice]) -> None:
    """Grey-scale images, all of one size."""
    sizes = {(int(s.dataset.Rows), int(s.dataset.Columns)) for s in slices}
    if len(sizes) > 1:
        listed = ", ".join(f"{c}×{r}" for r, c in sorted(sizes))
        raise VolumeReadError(path, f"the slices of the series differ in size: {listed}")
    samples = {int(s.dataset.get("SamplesPerPixel", 1)) for s in slices}
    if samples != {1}:
        raise VolumeReadError(path, "colour DICOM images (SamplesPerPixel > 1) are not supported")


def _sort(folder: Path, slices: list[_Slice]) -> tuple[float, list[float]]:
    """Sort slices in place along the slice normal; return the z spacing and the origin."""
    first = slices[0].dataset
    axes = _orientation(first)
    if axes is not None and all("ImagePositionPatient" in s.dataset for s in slices):
        for s in slices:
            s.position = float(_vector(s.dataset.ImagePositionPatient) @ axes[2])
        slices.sort(key=lambda s: s.position)
        spacing_z = _position_spacing(folder, [s.position for s in slices], first)
        corner = _vector(slices[0].dataset.ImagePositionPatient)
        return spacing_z, [float(corner @ axis) for axis in axes]
    if all("InstanceNumber" in s.dataset for s in slices):
        slices.sort(key=lambda s: int(s.dataset.InstanceNumber))
    else:
        warnings.warn(
            f"{folder}: the slices have neither positions nor instance numbers; "
            "they are stacked in file name order",
            VolumeReadWarning,
            stacklevel=4,
        )
    return _stated_spacing(first), [0.0, 0.0, 0.0]


def _orientation(dataset: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """Unit row, column and normal directions, or None without a usable orientation."""
    if "ImageOrientationPatient" not in dataset:
        return None
    cosines = _vector(dataset.ImageOrientationPatient)
    if cosines.shape != (6,):
        return None
    row, column = cosines[:3], cosines[3:]
    normal = np.cross(row, column)
    length = float(np.linalg.norm(normal))
    if not math.isfinite(length) or length < 1e-6:
        return None
    return row, column, normal / length


def _vector(value: Any) -> np.ndarray:
    return np.asarray([float(v) for v in value], dtype=float)


def _position_spacing(folder: Path, positions: list[float], dataset: Any) -> float:
    """Median distance between sorted slice positions (stated spacing for one slice)."""
    if len(positions) == 1:
        return _stated_spacing(dataset)
    steps = np.diff(positions)
    if np.min(steps) <= 1e-6 * max(1.0, float(np.max(np.abs(positions)))):
        raise VolumeReadError(
            folder,
            "several images share one slice position: the series holds more than one volume "
            "(e.g. echoes or time points)",
        )
    spacing = float(np.median(steps))
    if float(np.max(np.abs(steps - spacing))) > _UNEVEN * spacing:
        warnings.warn(
            f"{folder}: the slice distances vary from {np.min(steps):g} to {np.max(steps):g} "
            f"mm; using their median {spacing:g} mm",
            VolumeReadWarning,
            stacklevel=5,
        )
    return spacing


def _stated_spacing(dataset: Any) -> float:
    """SpacingBetweenSlices, else SliceThickness, else 1 (top level or shared groups)."""
    for keyword in ("SpacingBetweenSlices", "SliceThickness"):
        value = _attribute(dataset, keyword, "PixelMeasuresSequence")
        if value is not None and float(value) > 0:
            return float(value)
    return 1.0


def _pixel_spacing(dataset: Any) -> tuple[float, float]:
    """(row spacing, column spacing) in mm: the distance between rows and between columns."""
    value = _attribute(dataset, "PixelSpacing", "PixelMeasuresSequence")
    if value is None or len(value) != 2 or min(float(v) for v in value) <= 0:
        return 1.0, 1.0
    return float(value[0]), float(value[1])


def _attribute(dataset: Any, keyword: str, group: str) -> Any:
    """``keyword`` at the top level or in the shared functional group ``group`` (multi-frame)."""
    if keyword in dataset:
        return dataset.get(keyword)
    try:
        return dataset.SharedFunctionalGroupsSequence[0][group][0].get(keyword)
    except (AttributeError, IndexError, KeyError, TypeError):
        return None


def _rescale(dataset: Any) -> tuple[float, float]:
    slope = _attribute(dataset, "RescaleSlope", "PixelValueTransformationSequence")
    intercept = _attribute(dataset, "RescaleIntercept", "PixelValueTransformationSequence")
    return (1.0 if slope is None else float(slope), 0.0 if intercept is None else float(intercept))


def _stored_range(dataset: Any) -> tuple[int, int]:
    """Smallest and largest value the stored bits can hold."""
    bits = int(dataset.get("BitsStored", dataset.get("BitsAllocated", 16)))
    if int(dataset.get("PixelRepresentation", 0)) == 1:
        return -(2 ** (bits - 1)), 2 ** (bits - 1) - 1
    return 0, 2**bits - 1


def _target_dtype(slices: list[_Slice]) -> tuple[np.dtype | None, tuple[float, float]]:
    """Output type (None: keep the stored type) and the one slope/intercept of the series."""
    rescales = {_rescale(s.dataset) for s in slices}
    if len(rescales) > 1:
        return np.dtype(np.float32), (math.nan, math.nan)
    slope, intercept = rescales.pop()
    low, high = _stored_range(slices[0].dataset)
    return rescale_dtype(slope, intercept, low, high), (slope, intercept)


def _pixels(slice_: _Slice) -> np.ndarray:
    try:
        return slice_.dataset.pixel_array
    except Exception as exc:  # pydicom raises many types for bad or undecodable pixel data
        raise VolumeReadError(slice_.path, f"cannot decode the pixel data: {exc}") from exc


def _read_pixels(folder: Path, slices: list[_Slice], progress: Progress) -> np.ndarray:
    """Stack the slices' pixels, rescaled, into one ``[z, y, x]`` array."""
    first = slices[0].dataset
    target, (slope, intercept) = _target_dtype(slices)
    stored = _pixels(slices[0])
    dtype = stored.dtype if target is None else target
    shape = (len(slices), int(first.Rows), int(first.Columns))
    check_memory(folder, shape, dtype)
    out = np.empty(shape, dtype=dtype)
    for index, slice_ in enumerate(slices):
        pixels = stored if index == 0 else _pixels(slice_)
        if pixels.shape != shape[1:]:
            raise VolumeReadError(
                slice_.path, f"pixel data of shape {pixels.shape}, not {shape[1:]}"
            )
        if target is None:
            out[index] = pixels
        else:
            own_slope, own_intercept = (
                _rescale(slice_.dataset) if math.isnan(slope) else (slope, intercept)
            )
            out[index] = apply_rescale(pixels, own_slope, own_intercept, target)
        slice_.dataset = None  # release the pixel data read so far
        report(progress, _HEADER_SHARE + (1 - _HEADER_SHARE) * (index + 1) / len(slices))
    return out


def _read_multiframe(slice_: _Slice, progress: Progress) -> Decoded:
    """One file holding all slices as frames, in stored order."""
    dataset = slice_.dataset
    frames, rows, columns = int(dataset.NumberOfFrames), int(dataset.Rows), int(dataset.Columns)
    slope, intercept = _rescale(dataset)
    low, high = _stored_range(dataset)
    target = rescale_dtype(slope, intercept, low, high)
    check_memory(slice_.path, (frames, rows, columns), target or np.float32)
    pixels = _pixels(slice_)
    if pixels.shape != (frames, rows, columns):
        raise VolumeReadError(
            slice_.path,
            f"pixel data of shape {pixels.shape}, not {format_dims((frames, rows, columns))}",
        )
    data = pixels if target is None else apply_rescale(pixels, slope, intercept, target)
    row_mm, col_mm = _pixel_spacing(dataset)
    report(progress, 1.0)
    return Decoded(
        data=data,
        spacing=(col_mm, row_mm, _stated_spacing(dataset)),
        metadata=_metadata(dataset, frames),
    )


def _metadata(dataset: Any, count: int) -> dict[str, Any]:
    slope, intercept = _rescale(dataset)
    return {
        "slices": count,
        "modality": str(dataset.get("Modality", "")),
        "series_description": str(dataset.get("SeriesDescription", "")),
        "series_uid": str(dataset.get("SeriesInstanceUID", "")),
        "rescale_slope": slope,
        "rescale_intercept": intercept,
        "spacing_unit": "mm",
    }


def _has_dicom_magic(head: bytes) -> bool:
    return head[_PREAMBLE_BYTES : _PREAMBLE_BYTES + 4] == _MAGIC


def holds_dicom(folder: Path) -> bool:
    """Whether a folder holds at least one DICOM file (by suffix or magic)."""
    try:
        files = [p for p in folder.iterdir() if p.is_file()]
    except OSError:
        return False
    for file in files:
        if file.suffix.lower() == ".dcm":
            return True
    for file in files:
        try:
            with open(file, "rb") as stream:
                if _has_dicom_magic(stream.read(_PREAMBLE_BYTES + 4)):
                    return True
        except OSError:
            continue
    return False


FORMAT = Format(
    key="dicom",
    name="DICOM series",
    suffixes=(".dcm",),
    description="DICOM series: a folder of slices (or one file of it), or one multi-frame file",
    read=read_dicom,
    options=("series",),
    magic=_has_dicom_magic,
    claims_folder=holds_dicom,
)
