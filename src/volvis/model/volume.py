"""The volume: a read-only scalar grid with its physical geometry and derived statistics."""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

from volvis.model.gradient import compute_gradient, max_gradient_magnitude
from volvis.model.pyramid import Pyramid

#: The metadata keys of where a volume was read from, as ``volvis.io.read_volume`` records them:
#: the file or folder, and the reader options it was read with (absent when there were none).
SOURCE_PATH = "path"
READER_OPTIONS = "reader_options"
#: The metadata key of the patient directions of the volume's axes (``Volume.patient_axes``).
PATIENT_AXES = "patient_axes"

#: dtypes a volume may hold; anything else is converted by the reader that produced it.
SUPPORTED_DTYPES = tuple(
    np.dtype(t)
    for t in ("uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64")
)


def _native_readonly(data: np.ndarray) -> np.ndarray:
    """Return ``data`` C-contiguous, native byte order, write-protected (no copy if it can)."""
    array = np.asarray(data)
    if not array.dtype.isnative:
        array = array.astype(array.dtype.newbyteorder("="))
    array = np.ascontiguousarray(array)
    if array.flags.writeable:
        array = array.view()
        array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class Volume:
    """A scalar volume indexed ``data[z, y, x]`` (x fastest, as stored in the files).

    Parameters
    ----------
    data
        3-D array of a supported real dtype; stored read-only, integer data keeps its dtype.
    spacing
        Voxel size along (x, y, z) in physical units (usually mm); all positive.
    origin
        Physical position of voxel (0, 0, 0) along (x, y, z).
    name
        Short human-readable name (usually the file name).
    metadata
        Reader-specific facts (format, source path, header fields), shown by ``volvis info``.
    pyramid
        The multiresolution store the voxels are one level of (``volvis.model.pyramid``), so
        frames can read its finer levels; None for a volume held whole.
    pyramid_level
        Which of the pyramid's levels ``data`` holds.
    """

    data: np.ndarray
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = "volume"
    metadata: Mapping[str, Any] = field(default_factory=dict)
    pyramid: Pyramid | None = field(default=None, repr=False)
    pyramid_level: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def __post_init__(self) -> None:
        data = _native_readonly(self.data)
        if data.ndim != 3:
            raise ValueError(f"a volume needs 3 dimensions, got shape {data.shape}")
        if min(data.shape) < 1:
            raise ValueError(f"a volume needs at least one voxel per axis, got shape {data.shape}")
        if data.dtype not in SUPPORTED_DTYPES:
            raise ValueError(f"unsupported voxel type {data.dtype}")
        spacing = tuple(float(s) for s in self.spacing)
        if len(spacing) != 3 or not all(np.isfinite(s) and s > 0 for s in spacing):
            raise ValueError(f"spacing must be three positive numbers, got {self.spacing}")
        origin = tuple(float(o) for o in self.origin)
        if len(origin) != 3 or not all(np.isfinite(o) for o in origin):
            raise ValueError(f"origin must be three finite numbers, got {self.origin}")
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "spacing", spacing)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    def __reduce__(self) -> tuple[type, tuple]:
        """Pickle the voxels and the fields, not the cached derived data (so a volume travels
        to a worker process)."""
        fields = (self.data, self.spacing, self.origin, self.name, dict(self.metadata))
        return (type(self), (*fields, self.pyramid, self.pyramid_level))

    @property
    def shape_xyz(self) -> tuple[int, int, int]:
        """Number of voxels along (x, y, z)."""
        nz, ny, nx = self.data.shape
        return (nx, ny, nz)

    @property
    def extent_xyz(self) -> tuple[float, float, float]:
        """Physical size of the box spanned by the voxel centres, along (x, y, z).

        A single-voxel axis counts as one spacing thick: it is rendered as a slab of two
        identical voxels (docs/rendering.md).
        """
        sizes = (max(n - 1, 1) * s for n, s in zip(self.shape_xyz, self.spacing, strict=True))
        return tuple(sizes)  # type: ignore[return-value]

    @property
    def diagonal(self) -> float:
        """Length of the box diagonal in physical units."""
        return float(np.linalg.norm(self.extent_xyz))

    @property
    def length_unit(self) -> str:
        """Unit of the spacing and extents: ``metadata["spacing_unit"]`` ("mm"), else "units"."""
        return str(self.metadata.get("spacing_unit", "units"))

    @property
    def patient_axes(self) -> np.ndarray | None:
        """Where the x, y and z axes point in the patient: ``metadata[PATIENT_AXES]``.

        A float64 ``(3, 3)`` array whose rows are the unit directions of the x, y and z axes in
        the patient's LPS frame (DICOM's: +L to the patient's left, +P posterior, +S superior),
        as the reader found them (DICOM ImageOrientationPatient, NRRD ``space``, a NIfTI
        qform/sform); None when the file does not say.
        """
        rows = self.metadata.get(PATIENT_AXES)
        if rows is None:
            return None
        axes = np.asarray(rows, dtype=np.float64)
        return axes if axes.shape == (3, 3) and np.all(np.isfinite(axes)) else None

    def depth_along(self, direction: Any) -> float:
        """Length of the box's projection on the unit vector ``direction`` (x, y, z)."""
        return float(np.abs(np.asarray(direction, dtype=np.float64)) @ self.extent_xyz)

    @property
    def nbytes(self) -> int:
        """Size of the voxel array in bytes."""
        return int(self.data.nbytes)

    @cached_property
    def value_range(self) -> tuple[float, float]:
        """Smallest and largest voxel value (of the pyramid's finest level, for one level of a
        pyramid)."""
        if self.pyramid is not None:
            return self.pyramid.value_range
        return (float(self.data.min()), float(self.data.max()))

    @cached_property
    def sha256(self) -> str:
        """Content digest: SHA-256 of dtype, shape and voxel bytes (little-endian, C order)."""
        digest = hashlib.sha256()
        digest.update(f"{self.data.dtype.newbyteorder('<').str}{self.data.shape}".encode())
        digest.update(
            memoryview(self.data.astype(self.data.dtype.newbyteorder("<"), copy=False)).cast("B")
        )
        return digest.hexdigest()

    def histogram(self, bins: int = 256) -> tuple[np.ndarray, np.ndarray]:
        """Voxel counts over ``bins`` equal bins spanning the value range.

        For integer data with fewer distinct values than ``bins`` each bin holds one value.

        Returns
        -------
        counts, edges
            ``counts`` (int64) has ``bins`` entries (fewer for integer data with fewer distinct
            values), ``edges`` (float64) one more.
        """
        low, high = self.value_range
        if np.issubdtype(self.data.dtype, np.integer) and high - low + 1 <= bins:
            bins, value_span = int(high - low + 1), (low - 0.5, high + 0.5)
        else:
            value_span = (low, high) if high > low else (low - 0.5, high + 0.5)
        counts, edges = np.histogram(self.data, bins=bins, range=value_span)
        return counts.astype(np.int64), edges

    def gradient(self, progress: Callable[[float], None] | None = None) -> np.ndarray:
        """Gradient volume ``(nz, ny, nx, 4)`` float32: ``gx, gy, gz, |g|`` (computed once, cached).

        Parameters
        ----------
        progress
            Called with the fraction done while the volume is computed; not called when cached.
        """
        with self._lock:
            cached = self.__dict__.get("_gradient")
            if cached is None:
                cached = compute_gradient(self.data, progress)
                cached.flags.writeable = False
                self.__dict__["_gradient"] = cached
            return cached

    @property
    def has_gradient(self) -> bool:
        """Whether the gradient volume is already computed."""
        return "_gradient" in self.__dict__

    @cached_property
    def max_gradient(self) -> float:
        """Largest gradient magnitude (value units per voxel), from the gradient volume where it
        is computed, else in a pass over the voxels that stores nothing."""
        if self.has_gradient:
            return float(self.gradient()[..., 3].max())
        return max_gradient_magnitude(self.data)
