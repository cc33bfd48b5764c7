"""Writing a volume as an OME-Zarr image: a multiresolution pyramid (NGFF 0.5, Zarr v3).

Level 0 holds the voxels, each next level the level before halved along every axis (the mean of
2 × 2 × 2 blocks: ``volvis.analysis.downsample``), until the largest axis fits one chunk. Each
level's ``scale`` is its spacing and its ``translation`` puts a coarse voxel at the centre of its
block, so every level covers the same space. Chunks are compressed with Zarr's default codec
(zstd). The store is written into a hidden sibling folder and renamed into place when complete:
a store that is interrupted leaves no folder that looks complete, and an existing one is never
replaced.
"""

from __future__ import annotations

import os
import shutil
import uuid
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from volvis.analysis.downsample import halve
from volvis.model.volume import Volume

#: Default edge of a chunk, voxels (64³ uint16 chunks are 512 KiB before compression).
CHUNK_VOXELS = 64
#: NGFF unit names of the spacing units the readers give (``Volume.length_unit``).
NGFF_UNITS = {"mm": "millimeter", "µm": "micrometer", "nm": "nanometer", "cm": "centimeter"}


class StoreWriteError(ValueError):
    """An OME-Zarr store that cannot be written; the message names the path."""

    def __init__(self, path: Path, message: str) -> None:
        super().__init__(f"{path}: {message}")


def pyramid_shapes(shape_zyx: tuple[int, ...], chunk: int) -> list[tuple[int, ...]]:
    """The shapes of the levels of a volume of ``shape_zyx``: halved (rounding up) until the
    largest axis is at most ``chunk`` voxels."""
    shapes = [tuple(shape_zyx)]
    while max(shapes[-1]) > chunk and min(shapes[-1]) > 1:
        shapes.append(tuple(-(-n // 2) for n in shapes[-1]))
    return shapes


def write_omezarr(
    volume: Volume,
    path: str | os.PathLike[str],
    *,
    chunk: int = CHUNK_VOXELS,
    progress: Callable[[float], None] | None = None,
) -> Path:
    """Write ``volume`` to a new OME-Zarr store at ``path`` (see the module notes).

    Parameters
    ----------
    volume
        The voxels, spacing, origin and unit to write.
    path
        The store's folder; it must not exist.
    chunk
        Edge of the cubic chunks, voxels.
    progress
        Called with the fraction of the pyramid's voxels written (0..1).

    Returns
    -------
    pathlib.Path
        The store.

    Raises
    ------
    StoreWriteError
        ``path`` exists, or its folder cannot be written.
    """
    target = Path(path)
    if target.exists():
        raise StoreWriteError(target, "already exists; choose another name or remove it first")
    if not target.parent.is_dir():
        raise StoreWriteError(target, f"the folder {target.parent} does not exist")
    partial = target.with_name(f".{target.name}.partial-{uuid.uuid4().hex[:8]}")
    try:
        _write_levels(volume, partial, chunk, progress)
        os.replace(partial, target)
    except OSError as error:
        raise StoreWriteError(target, f"cannot write it: {error.strerror or error}") from None
    finally:
        if partial.exists():
            shutil.rmtree(partial, ignore_errors=True)
    return target


def _write_levels(
    volume: Volume, folder: Path, chunk: int, progress: Callable[[float], None] | None
) -> None:
    """The pyramid's arrays and its multiscale metadata, into ``folder``."""
    import zarr  # here: it takes 0.2 s to import, which every other command would pay

    shapes = pyramid_shapes(volume.data.shape, chunk)
    total = sum(int(np.prod(shape)) for shape in shapes)
    group = zarr.open_group(folder, mode="w-", zarr_format=3)
    data, written = volume.data, 0
    for number, shape in enumerate(shapes):
        if number:
            data = halve(data)
        array = group.create_array(
            str(number), shape=shape, dtype=data.dtype, chunks=tuple(min(chunk, n) for n in shape)
        )
        array[...] = data
        written += data.size
        if progress is not None:
            progress(written / total)
    group.attrs["ome"] = {
        "version": "0.5",
        "multiscales": [_multiscale(volume, len(shapes))],
    }


def _multiscale(volume: Volume, levels: int) -> dict[str, Any]:
    """NGFF multiscale metadata: z, y, x space axes and each level's scale and translation."""
    unit = NGFF_UNITS.get(volume.length_unit)
    axes = [{"name": name, "type": "space"} | ({"unit": unit} if unit else {}) for name in "zyx"]
    spacing = np.asarray(volume.spacing[::-1], dtype=np.float64)
    origin = np.asarray(volume.origin[::-1], dtype=np.float64)
    datasets = []
    for number in range(levels):
        factor = float(1 << number)
        transforms = [
            {"type": "scale", "scale": (spacing * factor).tolist()},
            {"type": "translation", "translation": (origin + (factor - 1) / 2 * spacing).tolist()},
        ]
        datasets.append({"path": str(number), "coordinateTransformations": transforms})
    return {"name": volume.name or "volume", "axes": axes, "datasets": datasets}
