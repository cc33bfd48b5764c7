"""Writing a volume as an OME-Zarr image: a multiresolution pyramid (NGFF 0.5, Zarr v3).

Level 0 holds the voxels, each next level the level before halved along every axis (the mean of
2 × 2 × 2 blocks: ``volvis.analysis.downsample``), until the largest axis fits one chunk. The
levels are written chunk by chunk, each from the one written before, so a volume mapped from its
file (larger than memory) streams through in bounded memory. Each
level's ``scale`` is its spacing and its ``translation`` puts a coarse voxel at the centre of its
block, so every level covers the same space. Chunks are compressed with Zarr's default codec
(zstd). The store is written into a hidden sibling folder and renamed into place when complete:
a store that is interrupted leaves no folder that looks complete, and an existing one is never
replaced.
"""

from __future__ import annotations

import itertools
import os
import shutil
import uuid
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from functools import partial
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from volvis.analysis.downsample import halve
from volvis.io.common import release_pages
from volvis.model.volume import Volume

#: Default edge of a chunk, voxels (64³ uint16 chunks are 512 KiB before compression).
CHUNK_VOXELS = 64
#: Threads that read, halve, compress and write chunks (zarr's codecs release the GIL).
WRITE_THREADS = 2
#: The group attribute of what volvis keeps beside NGFF's metadata (the patient's axes).
VOLVIS_KEY = "volvis"
#: NGFF unit names of the spacing units the readers give (``Volume.length_unit``).
NGFF_UNITS = {"mm": "millimeter", "µm": "micrometer", "nm": "nanometer", "cm": "centimeter"}


_T = TypeVar("_T")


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
    """The pyramid's arrays and its multiscale metadata, into ``folder``: level 0 from the
    voxels, each next level halved from the one just written, one chunk at a time on a few
    threads, so memory holds a few chunks whatever the volume's size (its voxels may be mapped
    from their file: ``volvis.io.common.mapped_reads``)."""
    import zarr  # here: it takes 0.2 s to import, which every other command would pay

    shapes = pyramid_shapes(volume.data.shape, chunk)
    total = sum(int(np.prod(shape)) for shape in shapes)
    group = zarr.open_group(folder, mode="w-", zarr_format=3)
    source: Any = volume.data
    written, low, high = 0, np.inf, -np.inf
    for number, shape in enumerate(shapes):
        chunks = tuple(min(chunk, n) for n in shape)
        array = group.create_array(str(number), shape=shape, dtype=volume.data.dtype, chunks=chunks)
        copy = partial(_copy_chunk if number == 0 else _halve_chunk, source, array)
        slabs = itertools.groupby(_chunk_boxes(shape, chunks), key=lambda box: box[0].stop)
        for z_stop, boxes in slabs:
            for voxels, block_low, block_high in _on_threads(copy, boxes):
                written += voxels
                if number == 0:
                    low, high = min(low, block_low), max(high, block_high)
                if progress is not None:
                    progress(written / total)
            release_pages(source, z_stop)
        source = array
    group.attrs["ome"] = {
        "version": "0.5",
        "multiscales": [_multiscale(volume, len(shapes))],
        "omero": _omero(volume.name, float(low), float(high)),
    }
    axes = volume.patient_axes
    if axes is not None:  # which way the patient lies: the opening view stands them up
        group.attrs[VOLVIS_KEY] = {"patient_axes": axes.tolist()}


def _on_threads(task: Callable[[Any], _T], items: Iterator[Any]) -> Iterator[_T]:
    """``task(item)`` for each item on ``WRITE_THREADS`` threads, results in order, with a few
    tasks in flight at a time (not one future per chunk of a large volume); an interruption
    (Ctrl+C) drops the tasks not yet begun."""
    pool = ThreadPoolExecutor(max_workers=WRITE_THREADS)
    pending: deque[Future[_T]] = deque()
    try:
        for item in items:
            pending.append(pool.submit(task, item))
            if len(pending) >= 4 * WRITE_THREADS:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
    finally:
        pool.shutdown(cancel_futures=True)


def _chunk_boxes(shape: tuple[int, ...], chunks: tuple[int, ...]) -> Iterator[tuple[slice, ...]]:
    """The regions of the chunks of an array of ``shape``, in storage order."""
    starts = [range(0, n, c) for n, c in zip(shape, chunks, strict=True)]
    for corner in itertools.product(*starts):
        yield tuple(slice(s, min(s + c, n)) for s, c, n in zip(corner, chunks, shape, strict=True))


def _copy_chunk(source: Any, target: Any, box: tuple[slice, ...]) -> tuple[int, Any, Any]:
    """Level 0: the voxels of ``box`` copied; returns the voxels written and their least and
    greatest value."""
    block = np.ascontiguousarray(source[box])
    target[box] = block
    return block.size, block.min(), block.max()


def _halve_chunk(finer: Any, target: Any, box: tuple[slice, ...]) -> tuple[int, Any, Any]:
    """A coarser level's chunk ``box``: the finer level's block of twice its size halved
    (``analysis.downsample.halve``; an odd last voxel is repeated as at the array's edge, so
    the chunks together equal the whole level halved); returns as :func:`_copy_chunk`."""
    doubled = tuple(
        slice(2 * s.start, min(2 * s.stop, n)) for s, n in zip(box, finer.shape, strict=True)
    )
    block = halve(np.asarray(finer[doubled]))
    target[box] = block
    return block.size, block.min(), block.max()


def _omero(name: str, low: float, high: float) -> dict[str, Any]:
    """NGFF ``omero`` rendering metadata: one grey channel whose window spans the value range
    ``low`` … ``high`` (a reader takes the finest level's range from its ``min`` and ``max``)."""
    window = {"min": low, "max": high, "start": low, "end": high}
    channel = {"label": name or "volume", "color": "FFFFFF", "active": True}
    return {"channels": [channel | {"window": window}], "rdefs": {"model": "greyscale"}}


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
