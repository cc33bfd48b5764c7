"""DICOM series (a folder of slice files, or one file of it) via pydicom.

Every file of one series is read: the series of the file given, the ``series`` option's UID, or
else the largest series in the folder. Slices are sorted by ImagePositionPatient projected on the
slice normal (InstanceNumber where positions are missing); RescaleSlope/Intercept are applied
(int16 where every result fits, float32 otherwise). Spacing comes from PixelSpacing and the
distance between slice positions. One multi-frame file is read frame by frame as stored. A
series sorted by position records where its axes point in the patient (ImageOrientationPatient
and the slice normal) as ``metadata["patient_axes"]`` (``Volume.patient_axes``).

Nothing is decoded before every slice has been checked from its header: a slice file that is
empty, cut short in its header, or whose pixel data is shorter than Rows × Columns × frames ×
BitsAllocated need, is an error naming the file (and its instance number and position), and so
is a gap in the slice positions (a slice missing from the folder). With ``allow_gaps=True`` such
slices are left out and gaps stacked over, with a VolumeReadWarning for each instead. The whole
stack must fit the memory available now. What pydicom warns is reported as VolumeReadWarning,
once per message.
"""

from __future__ import annotations

import math
import os
import struct
import warnings
import zlib
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from volvis.io.common import (
    Decoded,
    Progress,
    apply_rescale,
    check_memory,
    file_size,
    format_dims,
    release_pages,
    report,
    rescale_dtype,
    stack_array,
)
from volvis.io.errors import VolumeReadError, VolumeReadWarning
from volvis.io.library_notes import caught_notes
from volvis.io.registry import Format
from volvis.model.volume import PATIENT_AXES

_PREAMBLE_BYTES = 128
_MAGIC = b"DICM"
#: Share of the progress bar spent reading headers (the rest goes to pixel data).
_HEADER_SHARE = 0.2
#: Relative spread of slice distances beyond which the spacing is reported as uneven.
_UNEVEN = 0.01
#: A slice distance this many times the median one is a gap: slices are missing there.
_GAP = 1.5
#: The logger pydicom reports on (it warns the same messages too).
_PYDICOM_LOGGER = "pydicom"
#: DICOM's undefined length: encapsulated (compressed) pixel data, checked by its decoder.
_UNDEFINED_LENGTH = 0xFFFFFFFF
#: What a DICOM value of the wrong length, multiplicity or kind raises when it is used.
_VALUE_ERRORS = (
    TypeError,
    ValueError,
    AttributeError,
    IndexError,
    NotImplementedError,
    OverflowError,
    struct.error,  # a file cut inside an element's header
    zlib.error,  # a deflated transfer syntax over data that is not
)


@dataclass
class _Slice:
    path: Path
    dataset: Any
    position: float | None = None

    @property
    def where(self) -> str:
        """Where the header places the slice, e.g. ``"instance 4, position [-10, 20, 106] mm"``."""
        return _where(self.dataset)


@dataclass(frozen=True)
class _Broken:
    """A file of the series that holds no complete image, and why."""

    path: Path
    problem: str


def read_dicom(
    path: Path, progress: Progress = None, *, series: str | None = None, allow_gaps: bool = False
) -> Decoded:
    """Read one DICOM series from a folder, or the series a given file belongs to.

    ``series`` is the SeriesInstanceUID to read; ``allow_gaps`` reads a series with broken or
    missing slices (left out, with a warning each) instead of refusing it.
    """
    from pydicom.errors import BytesLengthException

    folder = path if path.is_dir() else path.parent
    try:
        with caught_notes(_PYDICOM_LOGGER) as notes:  # pydicom converts values when first used
            decoded = _read_series(path, folder, progress, series, bool(allow_gaps))
    except VolumeReadError:
        raise
    except (
        BytesLengthException,
        TypeError,
        ValueError,
        AttributeError,
        IndexError,
        NotImplementedError,
    ) as exc:
        # pydicom converts values when they are first used: a value of the wrong length,
        # multiplicity or kind surfaces here, from whichever attribute was read
        first_sentence = str(exc).split(". ")[0]
        raise VolumeReadError(
            path, f"a DICOM attribute is malformed or of an unexpected kind: {first_sentence}"
        ) from exc
    for message in notes.messages:
        warnings.warn(f"{folder}: pydicom: {message}", VolumeReadWarning, stacklevel=3)
    return decoded


def _read_series(
    path: Path, folder: Path, progress: Progress, series: str | None, allow_gaps: bool
) -> Decoded:
    """:func:`read_dicom` with pydicom's warnings caught."""
    if not path.is_dir() and series is None:
        series = str(_dataset(path, required=True).get("SeriesInstanceUID", ""))
    found, unreadable, empty = _scan(folder, progress)
    slices = _series(folder, found, series)
    broken = unreadable + _broken_slices(found, slices, empty)
    slices = _complete(folder, slices, broken, allow_gaps)
    first = slices[0].dataset
    _check_pixels(path, slices)
    frames = _whole_number(slices[0].path, first, "NumberOfFrames", 1)
    if len(slices) == 1 and frames > 1:
        return _read_multiframe(slices[0], progress)
    spacing_z, origin = _sort(folder, slices, allow_gaps)
    data = _read_pixels(folder, slices, progress)
    row_mm, col_mm = _pixel_spacing(first)
    metadata = _metadata(first, len(slices))
    axes = _orientation(first)
    if axes is not None and slices[0].position is not None:
        metadata[PATIENT_AXES] = [axis.tolist() for axis in axes]  # z: along the slice normal
    return Decoded(data=data, spacing=(col_mm, row_mm, spacing_z), origin=origin, metadata=metadata)


class _ReadsWithinFile:
    """A binary file whose ``read(n)`` never asks for more than is left in it: Python allocates
    ``n`` bytes before reading, and a damaged element length makes pydicom ask for gigabytes.

    Made from an open file, or like ``open(path, "rb")`` (pydicom reopens deferred values with
    the type of the file it was given).
    """

    def __init__(self, source: BinaryIO | str | os.PathLike[str], mode: str = "rb") -> None:
        opened = isinstance(source, str | os.PathLike)
        # closed by __exit__ (or by the owner of the file it was given)
        self._stream = open(source, mode) if opened else source  # noqa: SIM115
        self._size = os.fstat(self._stream.fileno()).st_size

    def read(self, count: int | None = -1) -> bytes:
        if count is None or count < 0:
            return self._stream.read()
        return self._stream.read(min(count, max(self._size - self._stream.tell(), 0)))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)

    def __enter__(self) -> _ReadsWithinFile:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._stream.close()


def _dataset(path: Path, *, required: bool = False) -> Any:
    """A file's data set with the pixel data left on disk; None when it is not DICOM."""
    import pydicom
    from pydicom.errors import InvalidDicomError

    try:
        with open(path, "rb") as stream:
            return pydicom.dcmread(_ReadsWithinFile(stream), defer_size="4 KB")
    except InvalidDicomError as exc:
        if required:
            raise VolumeReadError(path, f"not a DICOM file: {exc}") from exc
        return None
    except (OSError, EOFError, KeyError, *_VALUE_ERRORS) as exc:
        raise VolumeReadError(path, f"cannot read the DICOM file: {exc}") from exc


def _scan(folder: Path, progress: Progress) -> tuple[list[_Slice], list[_Broken], list[Path]]:
    """The DICOM files of a folder, those pydicom cannot read, and the empty files (files that
    are not DICOM are skipped)."""
    try:
        files = sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith("."))
    except OSError as exc:
        raise VolumeReadError(folder, f"cannot list the folder: {exc.strerror or exc}") from exc
    found, unreadable, empty = [], [], []
    for number, file in enumerate(files):
        report(progress, _HEADER_SHARE * number / len(files))
        if file_size(file) == 0:
            empty.append(file)
            continue
        try:
            dataset = _dataset(file)
        except VolumeReadError as exc:
            unreadable.append(_Broken(file, exc.problem))
            continue
        if dataset is not None:
            found.append(_Slice(file, dataset))
    if not any(_is_image(s.dataset) for s in found):
        if unreadable:
            raise VolumeReadError(unreadable[0].path, unreadable[0].problem)
        raise VolumeReadError(folder, "the folder holds no DICOM image files")
    return found, unreadable, empty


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
                "(--series UID) for another",
                VolumeReadWarning,
                stacklevel=4,
            )
    elif wanted not in counts:
        held = ", ".join(f"{uid} ({count} images)" for uid, count in counts.most_common(10))
        raise VolumeReadError(
            folder,
            f"no images of series {wanted!r} (option series=UID, --series UID) in the folder; "
            f"it holds {held}",
        )
    return [
        s
        for s in slices
        if _is_image(s.dataset) and str(s.dataset.get("SeriesInstanceUID", "")) == wanted
    ]


def _broken_slices(found: list[_Slice], chosen: list[_Slice], empty: list[Path]) -> list[_Broken]:
    """Files that look like slices of the chosen series but hold no image: of its kind (SOP
    class) with an incomplete header, or empty files named like its files (same suffix)."""
    kinds = {str(s.dataset.get("SOPClassUID", "")) for s in chosen}
    suffixes = {s.path.suffix.lower() for s in chosen}
    incomplete = [
        _Broken(s.path, f"this image file ({s.where}) has an incomplete header or no pixels")
        for s in found
        if not _is_image(s.dataset) and str(s.dataset.get("SOPClassUID", "?")) in kinds
    ]
    cut = "the file is empty (a slice of the series cut to nothing?)"
    return incomplete + [_Broken(path, cut) for path in empty if path.suffix.lower() in suffixes]


def _complete(
    folder: Path, slices: list[_Slice], broken: list[_Broken], allow_gaps: bool
) -> list[_Slice]:
    """The slices whose pixel data is all there. ``broken`` files, and slices with too little
    pixel data, are refused, or with ``allow_gaps`` left out with a warning each."""
    kept = []
    for slice_ in slices:
        problem = _pixel_problem(slice_)
        if problem is None:
            kept.append(slice_)
        else:
            broken.append(_Broken(slice_.path, problem))
    if broken and not allow_gaps:
        raise VolumeReadError(
            broken[0].path,
            f"{broken[0].problem}; allow_gaps=True (--allow-gaps) reads the series without it",
        )
    for b in broken:
        warnings.warn(
            f"{b.path}: {b.problem}; left out of the series", VolumeReadWarning, stacklevel=4
        )
    if not kept:
        raise VolumeReadError(folder, "no image of the series is complete")
    return kept


def _where(dataset: Any) -> str:
    """Instance number and position from a header, for messages."""
    parts = []
    if "InstanceNumber" in dataset:
        parts.append(f"instance {_as_written(dataset, 'InstanceNumber')}")
    if "ImagePositionPatient" in dataset:
        parts.append(f"position [{_as_written(dataset, 'ImagePositionPatient')}] mm")
    return ", ".join(parts) or "no instance number or position"


def _as_written(dataset: Any, keyword: str) -> str:
    """A header element's value as the file writes it (no conversion, which may fail)."""
    stored = dataset.get_item(keyword).value
    if isinstance(stored, bytes):
        stored = stored.decode("ascii", "replace").strip(" \0").split("\\")
    if isinstance(stored, str) or not isinstance(stored, Iterable):
        return str(stored)
    return ", ".join(str(value).strip() for value in stored)


def _pixel_problem(slice_: _Slice) -> str | None:
    """Why a slice's pixel data cannot hold the image its header declares; None when it can
    (or when it is encapsulated: compressed data is checked by its decoder)."""
    dataset = slice_.dataset
    element = dataset.get_item("PixelData", keep_deferred=True)
    declared = getattr(element, "length", None)  # a RawDataElement: as the file declares it
    if declared == _UNDEFINED_LENGTH:
        return None
    if element.value is not None or declared is None:
        held = len(element.value or b"")
    else:  # left on disk: what the file holds of it
        held = min(declared, file_size(slice_.path) - element.value_tell)
    needed = _pixel_bytes(slice_.path, dataset)
    if held >= needed:
        return None
    rows, columns = int(dataset.Rows), int(dataset.Columns)
    frames = _whole_number(slice_.path, dataset, "NumberOfFrames", 1)
    bits = int(dataset.get("BitsAllocated", 16))
    return (
        f"truncated ({slice_.where}): {columns}×{rows} pixels × {frames} frame(s) of {bits} "
        f"bits need {needed:,} bytes of pixel data, but the file holds {max(held, 0):,}"
    )


def _pixel_bytes(path: Path, dataset: Any) -> int:
    """Bytes of native pixel data the header declares (Rows × Columns × samples × frames ×
    BitsAllocated)."""
    count = (
        int(dataset.Rows)
        * int(dataset.Columns)
        * int(dataset.get("SamplesPerPixel", 1) or 1)
        * _whole_number(path, dataset, "NumberOfFrames", 1)
    )
    return math.ceil(count * int(dataset.get("BitsAllocated", 16)) / 8)


def _check_pixels(path: Path, slices: list[_Slice]) -> None:
    """Grey-scale images, all of one size."""
    sizes = {(int(s.dataset.Rows), int(s.dataset.Columns)) for s in slices}
    if len(sizes) > 1:
        listed = ", ".join(f"{c}×{r}" for r, c in sorted(sizes))
        raise VolumeReadError(path, f"the slices of the series differ in size: {listed}")
    samples = {int(s.dataset.get("SamplesPerPixel", 1)) for s in slices}
    if samples != {1}:
        raise VolumeReadError(path, "colour DICOM images (SamplesPerPixel > 1) are not supported")


def _sort(folder: Path, slices: list[_Slice], allow_gaps: bool) -> tuple[float, list[float]]:
    """Sort slices in place along the slice normal; return the z spacing and the origin."""
    first = slices[0].dataset
    axes = _orientation(first)
    if axes is not None and all("ImagePositionPatient" in s.dataset for s in slices):
        for s in slices:
            s.position = float(_vector(s.dataset.ImagePositionPatient) @ axes[2])
        slices.sort(key=lambda s: s.position)
        spacing_z = _position_spacing(folder, slices, allow_gaps)
        corner = _vector(slices[0].dataset.ImagePositionPatient)
        return spacing_z, [float(corner @ axis) for axis in axes]
    if all("InstanceNumber" in s.dataset for s in slices):
        slices.sort(key=_instance_number)
    else:
        warnings.warn(
            f"{folder}: the slices have neither positions nor instance numbers; "
            "they are stacked in file name order",
            VolumeReadWarning,
            stacklevel=4,
        )
    return _stated_spacing(first), [0.0, 0.0, 0.0]


def _instance_number(slice_: _Slice) -> int:
    """The slice's InstanceNumber."""
    return _whole_number(slice_.path, slice_.dataset, "InstanceNumber", 0)


def _whole_number(path: Path, dataset: Any, keyword: str, default: int) -> int:
    """An integer string (IS) element of the header, ``default`` where absent or empty; one
    clear error where it is not a whole number (``inf``, ``1e400``, text)."""
    try:
        return int(dataset.get(keyword, default) or default)
    except (TypeError, ValueError, OverflowError) as exc:
        written = _as_written(dataset, keyword)
        raise VolumeReadError(path, f"{keyword} {written!r} is not a whole number") from exc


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


def _position_spacing(folder: Path, slices: list[_Slice], allow_gaps: bool) -> float:
    """Median distance between the sorted slices' positions (stated spacing for one slice);
    a gap (slices missing) is refused, or with ``allow_gaps`` a warning."""
    if len(slices) == 1:
        return _stated_spacing(slices[0].dataset)
    positions = [s.position for s in slices]
    steps = np.diff(positions)
    if np.min(steps) <= 1e-6 * max(1.0, float(np.max(np.abs(positions)))):
        raise VolumeReadError(
            folder,
            "several images share one slice position: the series holds more than one volume "
            "(e.g. echoes or time points)",
        )
    spacing = float(np.median(steps))
    gaps = steps > _GAP * spacing
    for gap in np.flatnonzero(gaps):
        _report_gap(folder, slices[gap], slices[gap + 1], spacing, allow_gaps)
    regular = steps[~gaps]
    if float(np.max(np.abs(regular - spacing))) > _UNEVEN * spacing:
        warnings.warn(
            f"{folder}: the slice distances vary from {np.min(regular):g} to "
            f"{np.max(regular):g} mm; using their median {spacing:g} mm",
            VolumeReadWarning,
            stacklevel=5,
        )
    return spacing


def _report_gap(
    folder: Path, before: _Slice, after: _Slice, spacing: float, allow_gaps: bool
) -> None:
    """A gap between two neighbouring slices: an error, or with ``allow_gaps`` a warning."""
    distance = after.position - before.position
    missing = max(round(distance / spacing) - 1, 1)
    problem = (
        f"{'a slice is' if missing == 1 else f'about {missing} slices are'} missing between "
        f"{before.path.name} ({before.where}) and {after.path.name} ({after.where}): they lie "
        f"{distance:g} mm apart, the slice spacing is {spacing:g} mm"
    )
    if not allow_gaps:
        raise VolumeReadError(
            folder, f"{problem}; allow_gaps=True (--allow-gaps) reads the series with the gap"
        )
    warnings.warn(
        f"{folder}: {problem}; stacked as if they were adjacent", VolumeReadWarning, stacklevel=6
    )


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
    """Smallest and largest value the stored bits can hold (BitsStored, kept within the bits
    the values are decoded to: files get it wrong)."""
    decoded_bits = 8 * _stored_dtype(dataset).itemsize
    bits = int(dataset.get("BitsStored", dataset.get("BitsAllocated", 16)))
    bits = min(max(bits, 1), decoded_bits)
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


def _stored_dtype(dataset: Any) -> np.dtype:
    """The integer type pydicom decodes stored pixels to (BitsAllocated rounded up to 8, 16,
    32 or 64 bits; signed when PixelRepresentation is 1)."""
    bits = int(dataset.get("BitsAllocated", 16))
    size = next((n for n in (1, 2, 4, 8) if bits <= 8 * n), 8)
    return np.dtype(f"{'i' if int(dataset.get('PixelRepresentation', 0)) == 1 else 'u'}{size}")


def _pixels(slice_: _Slice) -> np.ndarray:
    try:
        return slice_.dataset.pixel_array
    except Exception as exc:  # pydicom raises many types for bad or undecodable pixel data
        raise VolumeReadError(slice_.path, f"cannot decode the pixel data: {exc}") from exc


def _read_pixels(folder: Path, slices: list[_Slice], progress: Progress) -> np.ndarray:
    """Stack the slices' pixels, rescaled, into one ``[z, y, x]`` array."""
    first = slices[0].dataset
    target, (slope, intercept) = _target_dtype(slices)
    shape = (len(slices), int(first.Rows), int(first.Columns))
    check_memory(folder, shape, _stored_dtype(first) if target is None else target,
                 mappable=True)  # fmt: skip
    stored = _pixels(slices[0])
    out = stack_array(folder, shape, stored.dtype if target is None else target)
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
        release_pages(out, index + 1)
        report(progress, _HEADER_SHARE + (1 - _HEADER_SHARE) * (index + 1) / len(slices))
    return out


def _read_multiframe(slice_: _Slice, progress: Progress) -> Decoded:
    """One file holding all slices as frames, in stored order."""
    dataset = slice_.dataset
    frames = _whole_number(slice_.path, dataset, "NumberOfFrames", 1)
    rows, columns = int(dataset.Rows), int(dataset.Columns)
    slope, intercept = _rescale(dataset)
    low, high = _stored_range(dataset)
    target = rescale_dtype(slope, intercept, low, high)
    check_memory(slice_.path, (frames, rows, columns), target or _stored_dtype(dataset))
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
    options=("series", "allow_gaps"),
    magic=_has_dicom_magic,
    claims_folder=holds_dicom,
)
