"""Volume readers behind one entry point, :func:`read_volume`.

A format is chosen by ``format=``, else by the file's magic bytes (which win over a wrong
suffix), else by its suffix; a folder is an OME-Zarr image, a DICOM series or a folder of TIFF
slices. Every problem with the input is one :class:`VolumeReadError` naming the file and the
problem.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from volvis.io import (
    dicom,
    fld,
    metaimage,
    nifti,
    npy,
    nrrd,
    omezarr,
    png,  # noqa: F401  (registers the writer of PNGs carrying a scene: volvis.model.scene)
    raw,
    registry,
    tiff,
    tuwien,
)
from volvis.io.common import OUTSIDE_FOLDER_ALLOWED, Progress, finish, report
from volvis.io.dask_volume import volume_from_dask
from volvis.io.errors import VolumeReadError, VolumeReadWarning
from volvis.io.registry import FormatInfo
from volvis.model import Volume

for _module in (fld, nrrd, metaimage, nifti, omezarr, dicom, tiff, npy, raw, tuwien):
    registry.register(_module.FORMAT)


def read_volume(
    path: str | os.PathLike[str],
    *,
    format: str | None = None,
    progress: Progress = None,
    allow_outside_folder: bool = False,
    **options: Any,
) -> Volume:
    """Read a volume file (or DICOM folder, OME-Zarr image) into a :class:`~volvis.model.Volume`.

    Parameters
    ----------
    path
        File, folder of DICOM (or TIFF) slices, or OME-Zarr image folder.
    format
        Force a format by key, name or suffix (``"raw"``, ``"NRRD"``, ``"nii"``); default: detect.
    progress
        Called with the fraction done (0..1) during large reads. Exceptions it raises (e.g. to
        cancel) propagate unchanged.
    allow_outside_folder
        Let a header (NHDR ``data file``, MetaImage ``ElementDataFile``, AVS ``file=``) name a
        data file outside its own folder; by default that is refused.
    **options
        Reader options, e.g. ``shape``, ``dtype``, ``spacing`` for raw files, ``index`` for a
        4-D NIfTI image; see :func:`supported_formats`.

    Returns
    -------
    Volume
        With ``name`` (the file or folder name) and ``metadata["format"]``, ``metadata["path"]``
        and, if any were given, ``metadata["reader_options"]``.

    Raises
    ------
    VolumeReadError
        For any problem with the input, before any large allocation where it can be known.
    """
    where = Path(os.fspath(path)).expanduser()
    guard = _GuardedProgress(progress)
    allowed = OUTSIDE_FOLDER_ALLOWED.set(bool(allow_outside_folder))
    try:
        fmt = _choose(where, format)
        registry.check_options(where, fmt, options)
        given = {**options, **({"format": format} if format is not None else {})}
        volume = finish(where, fmt.read(where, guard, **options), fmt.name, given)
    except VolumeReadError:
        raise
    except Exception as exc:
        if guard.raised is exc:
            raise
        raise VolumeReadError(where, _describe(exc)) from exc
    finally:
        OUTSIDE_FOLDER_ALLOWED.reset(allowed)
    report(guard, 1.0)
    return volume


def supported_formats() -> tuple[FormatInfo, ...]:
    """Every readable format as ``(name, suffixes, description)``, for file dialogs and help."""
    return tuple(fmt.info for fmt in registry.formats())


def _choose(path: Path, name: str | None) -> registry.Format:
    if not path.exists():
        raise VolumeReadError(path, "no such file or folder")
    if not path.is_dir():
        if not path.is_file():
            raise VolumeReadError(path, "not a regular file or folder")
        if path.stat().st_size == 0:
            raise VolumeReadError(path, "the file is empty")
    return registry.by_name(path, name) if name is not None else registry.detect(path)


def _describe(exc: Exception) -> str:
    if isinstance(exc, MemoryError):
        return "not enough memory to read it"
    if isinstance(exc, OSError):
        return f"cannot read it: {exc.strerror or exc}"
    return f"cannot read it: {type(exc).__name__}: {exc}"


class _GuardedProgress:
    """Forwards progress and remembers an exception the callback raised, so it propagates."""

    def __init__(self, callback: Progress) -> None:
        self.callback = callback
        self.raised: BaseException | None = None

    def __call__(self, fraction: float) -> None:
        if self.callback is None:
            return
        try:
            self.callback(fraction)
        except BaseException as exc:
            self.raised = exc
            raise


__all__ = [
    "FormatInfo",
    "VolumeReadError",
    "VolumeReadWarning",
    "read_volume",
    "supported_formats",
    "volume_from_dask",
]
