"""OME-Zarr images: one level of a multiscale pyramid (NGFF 0.4 on zarr v2, 0.5 on zarr v3).

The path is the folder of an image group (``name.ome.zarr``, or a group inside a larger store)
whose attributes hold ``multiscales`` (0.4: ``.zattrs``; 0.5: ``attributes.ome`` of
``zarr.json``); the first multiscale is read, through ``zarr`` and any codec it decodes. Its
axes name the space axes x, y (and z) in any order (transposed to ``[z, y, x]``), at most one
time and one channel axis (the ``time`` and ``channel`` options pick one, default 0) and other
axes of size 1. Spacing and origin are a level's scale and translation followed by the
multiscale-wide ones, in the unit the space axes name (``metadata["spacing_unit"]``; differing
units are converted to the x axis's).

The ``level`` option names the level frames read (0 is the finest); without it, the coarsest
whose voxels are no larger than a pixel of the image (:data:`SCREEN_PIXELS`, the finest where
that is not set). That level is read whole into memory when it fits the memory budget
(:func:`volvis.model.memory.memory_budget_bytes`; a 2-D image's level falls back to a coarser
one, with a VolumeReadWarning). A 3-D level larger than the budget is not read: an overview
level is (``overview``, else the finest within :data:`OVERVIEW_SHARE` of the budget and
:data:`OVERVIEW_BYTES`), and the volume carries the pyramid (``Volume.pyramid``, read by
:class:`OmeZarrRegions`), from which frames read the bricks they need. A level read whole is
checked first against the memory available now; ``metadata["ome_zarr_level"]`` says which level
is in memory, ``metadata["ome_zarr_levels"]`` lists them all.

Every file zarr asks for must be a regular file inside the folder (symbolic links resolved;
``allow_outside_folder`` lifts that), metadata at most ``HEADER_LIMIT_BYTES``, a chunk at most
what its chunk's voxels can need; a compressed chunk is checked before zarr decodes it not to
decode to more than its chunk holds (gzip, zlib, bzip2, LZMA by capped decompression, Blosc, LZ4
and Zstandard by the size their header declares). The metadata used is validated first: each
problem is one VolumeReadError naming it.
"""

from __future__ import annotations

import bz2
import contextlib
import functools
import itertools
import lzma
import math
import os
import threading
import warnings
import zlib
from collections import OrderedDict
from collections.abc import Callable, Iterator, Sequence
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from volvis.io.common import (
    HEADER_LIMIT_BYTES,
    Decoded,
    Progress,
    check_memory,
    data_file,
    file_size,
    format_bytes,
    format_dims,
    report,
)
from volvis.io.errors import DataOutsideFolder, VolumeReadError, VolumeReadWarning
from volvis.io.registry import Format
from volvis.model.memory import MEMORY_BUDGET_ENV, SizeError, memory_budget_bytes
from volvis.model.pyramid import Pyramid, PyramidLevel
from volvis.model.volume import PATIENT_AXES

#: The shorter side, in pixels, of the image a volume read in this context is drawn on whole
#: (the command line sets it from the image size and zoom): the automatic level is then the
#: coarsest whose voxels are no larger than a pixel (None: the finest within the budget).
SCREEN_PIXELS: ContextVar[float | None] = ContextVar("screen_pixels", default=None)

SUFFIXES = (".ome.zarr", ".zarr")
#: Metadata keys: the level opened and every level (path, shape, spacing, type and bytes).
LEVEL_KEY = "ome_zarr_level"
LEVELS_KEY = "ome_zarr_levels"
#: The level held in memory beside a pyramid read in bricks takes at most this share of the
#: memory budget and at most this many bytes (opening stays quick).
OVERVIEW_SHARE = 0.25
OVERVIEW_BYTES = 256 * 1024**2
#: Chunks smaller than this are read at most this many to an array (each costs zarr about a
#: millisecond, present or not: a header that cuts a level into tiny chunks would hang a read).
FINE_CHUNK_BYTES = 4096
MAX_FINE_CHUNKS = 2048
#: A level read whole is read in slabs of about this many bytes.
SLAB_BYTES = 64 * 1024**2
#: Decoded chunks kept by a reader of regions, bytes.
CHUNK_CACHE_BYTES = 512 * 1024**2
#: The least memory a pyramid's bricks may take, whatever the budget left.
MIN_BRICK_BUDGET_BYTES = 64 * 1024**2
#: The most pyramid levels a multiscale may list.
MAX_LEVELS = 64
#: The files of zarr metadata, by name.
_METADATA_FILES = frozenset({"zarr.json", ".zarray", ".zattrs", ".zgroup", ".zmetadata"})
#: The NGFF version of each zarr format, and the file that holds a group's attributes.
_NGFF_VERSIONS = {2: "0.4", 3: "0.5"}
_GROUP_FILES = {3: "zarr.json", 2: ".zattrs"}
#: Axis types by the axis names that imply them when an axis gives no type.
_IMPLIED_TYPES = {"x": "space", "y": "space", "z": "space", "t": "time", "c": "channel"}
#: NGFF's length units (UDUNITS-2 names): their short form and size in metres.
_UNITS = {
    "angstrom": ("Å", 1e-10),
    "picometer": ("pm", 1e-12),
    "nanometer": ("nm", 1e-9),
    "micrometer": ("µm", 1e-6),
    "millimeter": ("mm", 1e-3),
    "centimeter": ("cm", 1e-2),
    "decimeter": ("dm", 1e-1),
    "meter": ("m", 1.0),
    "kilometer": ("km", 1e3),
    "inch": ("in", 0.0254),
    "foot": ("ft", 0.3048),
}
#: Slack a compressed chunk may have over its voxels' bytes (codec headers, checksums, an
#: incompressible block): an eighth, and 64 KiB.
_STORED_SLACK_BYTES = 64 * 2**10
#: Bytes a chunk may decode to beyond its voxels' (a checksum inside the compressed data).
_DECODED_SLACK_BYTES = 1024
#: What zarr and its codecs raise on a damaged store (VolumeReadError is a ValueError too). Not
#: every Exception: the progress callback's cancel must pass through.
_ZARR_ERRORS = (
    ValueError,
    TypeError,
    KeyError,
    IndexError,
    AttributeError,
    NotImplementedError,
    OverflowError,
    RecursionError,
    RuntimeError,
    AssertionError,
    OSError,
    EOFError,
    zlib.error,
)


def read_omezarr(
    path: Path,
    progress: Progress = None,
    *,
    level: Any = None,
    time: Any = 0,
    channel: Any = 0,
    overview: Any = None,
) -> Decoded:
    """Read an OME-Zarr image group: the level frames read (``level``, else the coarsest no
    finer than a pixel of the image, :data:`SCREEN_PIXELS`), whole when it fits the memory
    budget, else an overview level (``overview``, else :func:`_overview_level`) with the pyramid
    beside it, from which frames read the bricks they need; ``time`` and ``channel`` pick the t
    and c index where there are such axes."""
    image = _open_image(path, time=time, channel=channel)
    levels, axes = image.levels, image.axes
    asked = _level_option(path, level, len(levels))
    held = _level_option(path, overview, len(levels), "overview")
    budget = _budget(path)
    target = asked if asked is not None else _screen_level(levels, axes)
    if held is not None:
        chosen, reason = held, f"overview={held} was asked for"
    elif image.is_3d and budget is not None and levels[target].nbytes(axes) > budget:
        chosen = _overview_level(levels, axes, budget)
        reason = (
            f"an overview: level {target} is larger than the memory budget of "
            f"{format_bytes(budget)}, and frames read its bricks from the store"
        )
    else:
        chosen, reason = _choose_level(path, levels, axes, asked, budget)
    bricked = image.is_3d and chosen > target
    data = _read_level(path, image.store, levels[chosen], axes, image.picks, progress)
    unit, factors = _unit(path, axes)
    spacing, origin = _physical(levels[chosen], axes, factors)
    pyramid = None
    if image.is_3d and len(levels) > 1:
        pyramid = _pyramid(path, image, factors, data, asked, budget, chosen)
    pinned = {"level": "auto" if asked is None else asked, "overview": chosen}
    return Decoded(
        data=data,
        spacing=spacing,
        origin=origin,
        metadata=_metadata(axes, levels, chosen, reason, image.picks, image.zarr_format, unit)
        | _patient_axes(image.attributes),
        chosen_options=pinned if bricked else {"level": chosen},
        pyramid=pyramid,
        pyramid_level=chosen,
    )


@dataclass
class _Image:
    """An opened image group: its zarr format, guarded store, axes, levels and picks."""

    zarr_format: int
    store: Any
    axes: list[_Axis]
    levels: list[_Level]
    picks: dict[str, int]
    attributes: dict[str, Any]

    @property
    def is_3d(self) -> bool:
        """Whether the image has a z axis (a pyramid is read in bricks only then)."""
        return any(axis.name == "z" for axis in self.axes)


def _open_image(path: Path, *, time: Any = 0, channel: Any = 0) -> _Image:
    """Open the image group at ``path`` and check its multiscale metadata."""
    zarr_format = _zarr_format(path)
    store = _guarded_store(path, zarr_format)
    with _zarr_problems(path, "cannot open the zarr group"):
        group = _open_group(path, store, zarr_format)
        attributes = group.attrs.asdict()
    multiscale = _multiscale(path, attributes, zarr_format)
    axes = _axes(path, multiscale.get("axes"))
    levels = _levels(path, group, multiscale, axes)
    picks = _picks(path, axes, time=time, channel=channel)
    return _Image(zarr_format, store, axes, levels, picks, attributes)


def _physical(
    level: _Level, axes: Sequence[_Axis], factors: Sequence[float]
) -> tuple[list[float], list[float]]:
    """A level's spacing and origin (x, y, z) in the unit of the x axis."""
    spacing = [s * f for s, f in zip(level.spacing_xyz(axes), factors, strict=True)]
    origin = [o * f for o, f in zip(level.origin_xyz(axes), factors, strict=True)]
    return spacing, origin


def _budget(path: Path) -> int | None:
    """The memory budget, bytes (None where the platform does not tell its memory)."""
    try:
        return memory_budget_bytes()
    except SizeError as error:
        raise VolumeReadError(path, str(error)) from None


def _overview_level(levels: Sequence[_Level], axes: Sequence[_Axis], budget: int) -> int:
    """The level held in memory beside a pyramid read in bricks: the finest within
    :data:`OVERVIEW_SHARE` of the memory budget and :data:`OVERVIEW_BYTES`, else the
    coarsest."""
    limit = min(budget * OVERVIEW_SHARE, OVERVIEW_BYTES)
    fitting = [n for n, level in enumerate(levels) if level.nbytes(axes) <= limit]
    return fitting[0] if fitting else len(levels) - 1


def _pyramid(
    path: Path,
    image: _Image,
    factors: Sequence[float],
    data: np.ndarray,
    asked: int | None,
    budget: int | None,
    opened: int,
) -> Pyramid:
    """The pyramid of ``image`` beside its level ``opened`` (``data``): its levels' grids, the
    value range the store records (``omero`` window limits; else the opened level's), and a
    reader of regions; bricks may take the memory budget less the opened level and the
    reader's chunks."""
    grids = []
    for level in image.levels:
        spacing, origin = _physical(level, image.axes, factors)
        chunk = level.array.shards or level.array.chunks
        chunk_xyz = [level._per_axis(image.axes, chunk, name, 1) for name in "xyz"]
        grids.append(
            PyramidLevel(
                tuple(level.sizes_xyz(image.axes)[::-1]), tuple(spacing), tuple(origin),
                tuple(int(c) for c in chunk_xyz[::-1]),
            )
        )  # fmt: skip
    total = budget if budget is not None else sum(grid.voxels for grid in grids) * data.itemsize
    return Pyramid(
        levels=tuple(grids),
        dtype=data.dtype,
        value_range=_recorded_range(image.attributes) or (float(data.min()), float(data.max())),
        read=OmeZarrRegions(str(path), image.picks),
        source=str(path),
        level_policy=asked,
        budget_bytes=max(MIN_BRICK_BUDGET_BYTES, total - data.nbytes - CHUNK_CACHE_BYTES),
    )


def _recorded_range(attributes: dict[str, Any]) -> tuple[float, float] | None:
    """The value range of the finest level as the store records it: the first channel's
    ``omero`` window ``min`` and ``max`` (NGFF 0.4 top level, 0.5 under ``ome``)."""
    omero = attributes.get("ome", attributes).get("omero")
    try:
        window = omero["channels"][0]["window"]
        low, high = float(window["min"]), float(window["max"])
    except (TypeError, KeyError, IndexError, ValueError):
        return None
    return (low, high) if math.isfinite(low) and math.isfinite(high) and low <= high else None


class OmeZarrRegions:
    """Reads boxes of an OME-Zarr image's levels (``Pyramid.read``), chunk by chunk through an
    LRU of decoded chunks (:data:`CHUNK_CACHE_BYTES`): the ghost border of one box is the
    inside of its neighbour's, so a chunk is decoded once for both. Opens the store on first
    use in each process (it pickles as the path and picks), with the same checks as a whole
    level. Chunks not cached are read a run along x at a time."""

    def __init__(self, path: str, picks: dict[str, int]) -> None:
        self.path, self.picks = path, dict(picks)
        self._image: _Image | None = None
        self._chunks: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self._held_bytes = 0
        self._lock = threading.Lock()

    def __getstate__(self) -> dict[str, Any]:
        return {"path": self.path, "picks": self.picks}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["path"], state["picks"])

    def __call__(
        self, level: int, start_zyx: tuple[int, int, int], stop_zyx: tuple[int, int, int]
    ) -> np.ndarray:
        path = Path(self.path)
        with self._lock:
            if self._image is None:
                self._image = _open_image(path, **self.picks)
            chosen = self._image.levels[level]
            chunk = _level_rule(path, self._image.store, chosen)
            edges = [chosen._per_axis(self._image.axes, chunk, name, 1) for name in "zyx"]
            out = np.empty([b - a for a, b in zip(start_zyx, stop_zyx, strict=True)],
                           dtype=np.dtype(chosen.array.dtype).newbyteorder("="))  # fmt: skip
            spans = [range(a // e, -(-b // e)) for a, b, e in zip(start_zyx, stop_zyx, edges,
                                                                  strict=True)]  # fmt: skip
            keys = list(itertools.product(*spans))
            for corner, block in self._pieces(level, keys, edges):
                _paste(out, start_zyx, corner, block)
            return out

    def _pieces(
        self, level: int, keys: list[tuple], edges: list[int]
    ) -> list[tuple[list[int], np.ndarray]]:
        """The decoded chunks ``keys`` of ``level`` as pieces ``(corner_zyx, voxels)``: those
        cached one by one, the others read a run along x at a time (zarr decodes the chunks of
        one call in parallel, and a run is pasted whole) and cached as views of their run."""
        hits = [key for key in keys if (level, key) in self._chunks]
        pieces = []
        for key in hits:
            self._chunks.move_to_end((level, key))
            pieces.append(([k * e for k, e in zip(key, edges, strict=True)],
                           self._chunks[(level, key)]))  # fmt: skip
        missing = sorted(set(keys).difference(hits))
        for (kz, ky), row in itertools.groupby(missing, key=lambda key: key[:2]):
            xs = [key[2] for key in row]
            for _step, run in itertools.groupby(enumerate(xs), key=lambda item: item[1] - item[0]):
                first, *rest = [x for _n, x in run]
                corner = [kz * edges[0], ky * edges[1], first * edges[2]]
                stop = [(kz + 1) * edges[0], (ky + 1) * edges[1], ((rest or [first])[-1] + 1)
                        * edges[2]]  # fmt: skip
                box = self._read_box(level, corner, stop)
                pieces.append((corner, box))
                for kx in range(first, (rest or [first])[-1] + 1):  # the run lives while they do
                    chunk = box[..., (kx - first) * edges[2] : (kx - first + 1) * edges[2]]
                    self._chunks[(level, (kz, ky, kx))] = chunk
                    self._held_bytes += chunk.nbytes
        while self._held_bytes > CHUNK_CACHE_BYTES and len(self._chunks) > len(keys):
            _key, dropped = self._chunks.popitem(last=False)
            self._held_bytes -= dropped.nbytes
        return pieces

    def _read_box(self, level: int, start_zyx: list[int], stop_zyx: list[int]) -> np.ndarray:
        """The voxels ``[z, y, x]`` of ``level`` in a box (cut to the level), in one read."""
        path, image = Path(self.path), self._image
        chosen = image.levels[level]
        sizes = chosen.sizes_xyz(image.axes)[::-1]
        spans = zip("zyx", start_zyx, stop_zyx, sizes, strict=True)
        box = {name: (a, min(b, n)) for name, a, b, n in spans}
        index = _index(path, chosen, image.axes, image.picks)
        for number, axis in enumerate(image.axes):
            if axis.kind == "space":
                index[number] = slice(*box[axis.name])
        names = "".join(axis.name for axis in image.axes if axis.kind == "space")
        with _zarr_problems(path, f"cannot read the array '{chosen.path}'"):
            stored = chosen.array[tuple(index)]
            if names == "zyx":  # the usual order: no copy
                return stored
            out = np.empty([b - a for a, b in box.values()], dtype=stored.dtype)
            _stored_order(out, image.axes)[...] = stored
            return out


def _paste(out: np.ndarray, start_zyx: Sequence[int], corner_zyx: Sequence[int], block) -> None:
    """Copy the part of ``block`` (whose voxel 0 is at ``corner_zyx``) that falls in ``out``
    (whose voxel 0 is at ``start_zyx``)."""
    inside, placed = [], []
    for a, n, c, size in zip(start_zyx, out.shape, corner_zyx, block.shape, strict=True):
        low, high = max(a, c), min(a + n, c + size)
        inside.append(slice(low - c, high - c))
        placed.append(slice(low - a, high - a))
    out[tuple(placed)] = block[tuple(inside)]


# --- the store ---------------------------------------------------------------------------


def _zarr_format(folder: Path) -> int:
    """3 for a folder with ``zarr.json``, 2 for one with ``.zattrs`` or ``.zgroup``."""
    if not folder.is_dir():
        raise VolumeReadError(folder, "an OME-Zarr image is a folder (name.ome.zarr), not a file")
    if (folder / "zarr.json").exists():
        return 3
    if (folder / ".zattrs").exists() or (folder / ".zgroup").exists():
        return 2
    raise VolumeReadError(
        folder, "the folder holds no zarr group (neither zarr.json nor .zattrs and .zgroup)"
    )


def _open_group(path: Path, store: Any, zarr_format: int) -> Any:
    """The image group, read-only (its own metadata only, never consolidated metadata)."""
    import zarr
    from zarr.errors import ContainsArrayError

    try:
        return zarr.open_group(store, mode="r", zarr_format=zarr_format, use_consolidated=False)
    except ContainsArrayError:
        raise VolumeReadError(
            path, "the folder is a zarr array; an OME-Zarr image is a group of arrays"
        ) from None


@contextlib.contextmanager
def _zarr_problems(path: Path, doing: str) -> Iterator[None]:
    """zarr's and its codecs' errors as one VolumeReadError saying what was being done."""
    try:
        yield
    except VolumeReadError:
        raise
    except _ZARR_ERRORS as exc:
        detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise VolumeReadError(path, f"{doing}: {detail}") from exc


@dataclass(frozen=True)
class _ChunkRule:
    """What the chunks of the level being read may hold: their keys' prefix, their voxels'
    bytes and the codec whose decoded size is checked (None: none, or one without a check)."""

    prefix: str
    decoded_bytes: int
    codec: str | None

    @property
    def stored_bytes(self) -> int:
        return self.decoded_bytes + self.decoded_bytes // 8 + _STORED_SLACK_BYTES


def _guarded_store(folder: Path, zarr_format: int) -> Any:
    """A zarr store of ``folder`` that checks every file before zarr reads it."""
    return _guarded_store_class()(folder, zarr_format)


@functools.cache
def _guarded_store_class() -> type:
    """The class of :func:`_guarded_store` (made on first use: zarr takes a while to import)."""
    from zarr.storage import LocalStore, WrapperStore

    class GuardedStore(WrapperStore[LocalStore]):
        """A read-only local store whose files are checked before they are read: inside the
        group's folder, regular, and of a size their role allows; chunks also by their codec's
        decoded size."""

        def __init__(self, folder: Path, zarr_format: int) -> None:
            super().__init__(LocalStore(folder, read_only=True))
            self.folder = folder
            self.header = folder / _GROUP_FILES[zarr_format]
            self.zarr_format = zarr_format
            self.rule: _ChunkRule | None = None

        def _with_store(self, store: LocalStore) -> GuardedStore:
            copy = type(self)(self.folder, self.zarr_format)
            copy._store, copy.rule = store, self.rule
            return copy

        def _chunk_rule(self, key: str) -> _ChunkRule | None:
            if PurePosixPath(key).name in _METADATA_FILES:
                return None
            if self.rule is not None and key.startswith(self.rule.prefix):
                return self.rule
            raise VolumeReadError(self.folder, f"zarr asked for an unexpected file '{key}'")

        def _check_file(self, key: str, rule: _ChunkRule | None) -> None:
            """Refuse the file of ``key`` if it must not be read (a missing one is zarr's
            business: a chunk missing holds the fill value)."""
            if not os.path.lexists(self.folder / key):
                return
            try:
                file = data_file(self.header, key, "zarr file")
            except DataOutsideFolder:
                raise
            except VolumeReadError:  # it exists: a folder, a device, a link to nothing
                raise VolumeReadError(
                    self.folder, f"the zarr file '{key}' is not a regular file"
                ) from None
            size, limit = file_size(file), HEADER_LIMIT_BYTES if rule is None else rule.stored_bytes
            if size > limit:
                role = "a metadata file" if rule is None else "one chunk of the level"
                raise VolumeReadError(
                    self.folder,
                    f"the zarr file '{key}' holds {format_bytes(size)}, more than {role} may "
                    f"({format_bytes(limit)})",
                )

        async def get(self, key: str, prototype: Any = None, byte_range: Any = None) -> Any:
            rule = self._chunk_rule(key)
            self._check_file(key, rule)
            value = await self._store.get(key, prototype, byte_range)
            if value is not None and rule is not None and byte_range is None:
                _check_decoded_size(self.folder / key, rule, value.to_bytes())
            return value

        async def get_partial_values(self, prototype: Any, key_ranges: Any) -> Any:
            key_ranges = list(key_ranges)
            for key, _ in key_ranges:
                self._check_file(key, self._chunk_rule(key))
            return await self._store.get_partial_values(prototype, key_ranges)

    return GuardedStore


# --- decoded sizes of compressed chunks --------------------------------------------------


def _streamed_size_beyond(new_decompressor: Callable[[], Any], data: bytes, cap: int) -> bool:
    """Whether ``data`` (one or more concatenated streams) decompresses to more than ``cap``
    bytes, asking for no more than ``cap + 1`` of them (damaged data: what decoded so far)."""
    total = 0
    while data and total <= cap:
        decompressor = new_decompressor()
        try:
            total += len(decompressor.decompress(data, cap + 1 - total))
        except (zlib.error, OSError, EOFError, ValueError, lzma.LZMAError):
            break
        if not decompressor.eof:
            break
        data = decompressor.unused_data
    return total > cap


def _zstd_declared_size(data: bytes) -> int | None:
    """The decoded size a Zstandard frame's header declares; None when it declares none."""
    if len(data) < 5:
        return 0  # not a frame: the codec says what is wrong with it
    descriptor = data[4]
    single_segment = (descriptor >> 5) & 1
    start = 5 + (1 - single_segment) + (0, 1, 2, 4)[descriptor & 3]
    length = (single_segment, 2, 4, 8)[descriptor >> 6]
    if length == 0:
        return None
    return int.from_bytes(data[start : start + length], "little") + (256 if length == 2 else 0)


def _declared_size(data: bytes, codec: str) -> int | None:
    """The decoded size a Blosc, LZ4 (numcodecs) or Zstandard chunk's header declares."""
    if codec == "blosc":
        return int.from_bytes(data[4:8], "little")
    if codec == "lz4":
        return int.from_bytes(data[:4], "little")
    return _zstd_declared_size(data)


#: Decompressors of the codecs checked by decompressing with a cap, by codec name.
_STREAMED = {
    "gzip": lambda: zlib.decompressobj(zlib.MAX_WBITS | 16),
    "zlib": lambda: zlib.decompressobj(zlib.MAX_WBITS),
    "bz2": bz2.BZ2Decompressor,
    "lzma": lzma.LZMADecompressor,
}
#: The codecs whose header declares the decoded size.
_DECLARED = frozenset({"blosc", "lz4", "zstd"})
#: Codecs that neither expand nor compress (checksums, byte order, axis order).
_PLAIN_CODECS = frozenset({"bytes", "endian", "crc32c", "crc32", "adler32", "transpose"})


def _check_decoded_size(file: Path, rule: _ChunkRule, data: bytes) -> None:
    """Refuse a compressed chunk that decodes to more than its chunk's voxels."""
    cap = rule.decoded_bytes + _DECODED_SLACK_BYTES
    if rule.codec in _STREAMED:
        beyond = _streamed_size_beyond(_STREAMED[rule.codec], data, cap)
    elif rule.codec in _DECLARED:
        declared = _declared_size(data, rule.codec)
        if declared is None:
            raise VolumeReadError(file, "the zstd chunk does not declare its decoded size")
        beyond = declared > cap
    else:
        return
    if beyond:
        raise VolumeReadError(
            file,
            f"the {rule.codec} chunk decodes to more than the {rule.decoded_bytes:,} bytes of "
            "its chunk's voxels",
        )


def _compressor(path: Path, where: str, array_metadata: dict[str, Any]) -> str | None:
    """The codec that decompresses a chunk's stored bytes (None: none, or not a known one);
    more than one compressor is refused (the inner one's output could not be bounded)."""
    if "codecs" in array_metadata:  # zarr v3: the whole chain (bytes or sharding among them)
        names = [str(codec.get("name", "")) for codec in array_metadata["codecs"]]
    else:  # zarr v2
        names = [str((array_metadata.get("compressor") or {}).get("id", "bytes"))]
    names = [name.removeprefix("numcodecs.") for name in names]
    compressors = [
        name for name in names if name not in _PLAIN_CODECS and name != "sharding_indexed"
    ]
    if len(compressors) > 1:
        raise VolumeReadError(
            path, f"{where} chains several compressors ({', '.join(compressors)}); one at most"
        )
    return compressors[0] if compressors else None


# --- the multiscales metadata -------------------------------------------------------------


def _multiscale(path: Path, attributes: dict[str, Any], zarr_format: int) -> dict[str, Any]:
    """The first multiscale of the group's attributes, of the NGFF version its zarr format
    carries."""
    version = _NGFF_VERSIONS[zarr_format]
    if zarr_format == 3:
        ome = attributes.get("ome")
        if not isinstance(ome, dict):
            raise VolumeReadError(path, "the zarr group is not an OME-Zarr image (no 'ome' key)")
        if str(ome.get("version", version)) != version:
            raise VolumeReadError(
                path, f"OME-Zarr version {str(ome.get('version'))[:20]!r} on zarr v3 (0.5 is read)"
            )
        attributes = ome
    multiscales = attributes.get("multiscales")
    if not isinstance(multiscales, list) or not multiscales:
        hint = (
            f"; it is a bioformats2raw collection: open one of its images, e.g. {path / '0'}"
            if "bioformats2raw.layout" in attributes
            else ""
        )
        raise VolumeReadError(
            path, f"the zarr group is not an OME-Zarr image (no 'multiscales' list){hint}"
        )
    first = multiscales[0]
    if not isinstance(first, dict):
        raise VolumeReadError(path, "multiscales[0] is not an object")
    if zarr_format == 2 and str(first.get("version", version)) != version:
        raise VolumeReadError(
            path,
            f"OME-Zarr version {str(first.get('version'))[:20]!r} on zarr v2 (0.4 is read)",
        )
    return first


@dataclass(frozen=True)
class _Axis:
    """One axis of the multiscale: its name, its kind and its unit (None: none given)."""

    name: str
    kind: str  # "space", "time", "channel" or "other"
    unit: str | None


def _axes(path: Path, listed: Any) -> list[_Axis]:
    """The axes of a multiscale; the space axes must be x, y and optionally z."""
    if not isinstance(listed, list) or not 2 <= len(listed) <= 5:
        raise VolumeReadError(path, "multiscales[0].axes must list 2 to 5 axes")
    axes = []
    for number, entry in enumerate(listed):
        where = f"multiscales[0].axes[{number}]"
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise VolumeReadError(path, f"{where} needs a 'name'")
        name, kind, unit = entry["name"], entry.get("type"), entry.get("unit")
        if kind is None:
            kind = _IMPLIED_TYPES.get(name, "other")
        if not isinstance(kind, str) or not (unit is None or isinstance(unit, str)):
            raise VolumeReadError(path, f"{where}: 'type' and 'unit' must be strings")
        axes.append(
            _Axis(name[:40], kind if kind in ("space", "time", "channel") else "other", unit)
        )
    names = [axis.name for axis in axes]
    if len(set(names)) != len(names):
        raise VolumeReadError(path, f"multiscales[0].axes repeat a name: {names}")
    space = sorted(axis.name for axis in axes if axis.kind == "space")
    if space not in (["x", "y"], ["x", "y", "z"]):
        raise VolumeReadError(
            path, f"the space axes must be x, y and z (or x and y), not {space or 'none'}"
        )
    for kind in ("time", "channel"):
        if sum(axis.kind == kind for axis in axes) > 1:
            raise VolumeReadError(path, f"multiscales[0].axes has more than one {kind} axis")
    return axes


@dataclass(frozen=True)
class _Level:
    """One pyramid level: its dataset path, zarr array and physical transformation."""

    path: str
    array: Any
    scale: tuple[float, ...]
    translation: tuple[float, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(int(s) for s in self.array.shape)

    def sizes_xyz(self, axes: Sequence[_Axis]) -> list[int]:
        """Voxels along x, y, z (1 along a missing z)."""
        return [self._per_axis(axes, self.shape, name, 1) for name in "xyz"]

    def spacing_xyz(self, axes: Sequence[_Axis]) -> list[float]:
        return [self._per_axis(axes, self.scale, name, 1.0) for name in "xyz"]

    def origin_xyz(self, axes: Sequence[_Axis]) -> list[float]:
        return [self._per_axis(axes, self.translation, name, 0.0) for name in "xyz"]

    @staticmethod
    def _per_axis(axes: Sequence[_Axis], values: Sequence[Any], name: str, missing: Any) -> Any:
        found = [v for axis, v in zip(axes, values, strict=True) if axis.name == name]
        return found[0] if found else missing

    def nbytes(self, axes: Sequence[_Axis]) -> int:
        """Bytes of the volume this level holds (one time point and channel)."""
        return math.prod(self.sizes_xyz(axes)) * np.dtype(self.array.dtype).itemsize

    def describe(self, axes: Sequence[_Axis]) -> dict[str, Any]:
        """Path, shape (x, y, z), spacing (x, y, z), voxel type and bytes, JSON-ready."""
        return {
            "path": self.path,
            "shape_xyz": self.sizes_xyz(axes),
            "spacing_xyz": self.spacing_xyz(axes),
            "dtype": np.dtype(self.array.dtype).name,
            "nbytes": self.nbytes(axes),
        }


def _levels(
    path: Path, group: Any, multiscale: dict[str, Any], axes: Sequence[_Axis]
) -> list[_Level]:
    """The levels of a multiscale, finest first, each array opened and checked against the
    axes."""
    datasets = multiscale.get("datasets")
    if not isinstance(datasets, list) or not 1 <= len(datasets) <= MAX_LEVELS:
        raise VolumeReadError(
            path, f"multiscales[0].datasets must list 1 to {MAX_LEVELS} pyramid levels"
        )
    overall = _transformations(
        path, multiscale.get("coordinateTransformations", []), len(axes), "multiscales[0]"
    )
    levels = []
    for number, dataset in enumerate(datasets):
        where = f"multiscales[0].datasets[{number}]"
        if not isinstance(dataset, dict):
            raise VolumeReadError(path, f"{where} is not an object")
        dataset_path = _dataset_path(path, dataset.get("path"), where)
        scale, translation = _transformations(
            path, dataset.get("coordinateTransformations"), len(axes), where, required=True
        )
        array = _array(path, group, dataset_path, where, len(axes))
        levels.append(
            _Level(
                dataset_path,
                array,
                tuple(s * o for s, o in zip(scale, overall[0], strict=True)),
                tuple(
                    t * o + u for t, o, u in zip(translation, overall[0], overall[1], strict=True)
                ),
            )
        )
    _check_order(path, levels, axes)
    return levels


def _dataset_path(path: Path, value: Any, where: str) -> str:
    """A dataset's path: relative, of plain names, never leaving the group's folder."""
    if not isinstance(value, str) or not value:
        raise VolumeReadError(path, f"{where} needs a 'path'")
    shown = value[:80]
    if value.startswith("/") or "\\" in value or "\x00" in value:
        raise VolumeReadError(path, f"{where}.path {shown!r} is not a path inside the group")
    if any(part in ("", ".", "..") for part in value.split("/")):
        raise VolumeReadError(
            path, f"{where}.path {shown!r} leaves the image group's folder or names it oddly"
        )
    return value


def _transformations(
    path: Path, value: Any, count: int, where: str, *, required: bool = False
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The scale and translation of a ``coordinateTransformations`` list (one scale, then
    optionally one translation, each of ``count`` numbers)."""
    where = f"{where}.coordinateTransformations"
    if value is None and not required:
        value = []
    if not isinstance(value, list) or len(value) > 2 or (required and not value):
        raise VolumeReadError(path, f"{where} must be a scale and optionally a translation")
    scale, translation = (1.0,) * count, (0.0,) * count
    kinds = [entry.get("type") if isinstance(entry, dict) else None for entry in value]
    if kinds not in ([], ["scale"], ["scale", "translation"]):
        raise VolumeReadError(
            path, f"{where} must be a scale and optionally a translation, not {kinds}"
        )
    for entry in value:
        kind = entry["type"]
        numbers = _numbers(path, entry.get(kind), count, f"{where}: {kind}")
        if kind == "scale":
            if min(numbers) <= 0:
                raise VolumeReadError(path, f"{where}: scale {list(numbers)} must be positive")
            scale = numbers
        else:
            translation = numbers
    return scale, translation


def _numbers(path: Path, value: Any, count: int, label: str) -> tuple[float, ...]:
    """``count`` finite numbers (not booleans)."""
    if (
        not isinstance(value, list)
        or len(value) != count
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    ):
        raise VolumeReadError(path, f"{label} must be a list of {count} numbers (one per axis)")
    numbers = tuple(float(v) for v in value)
    if not all(math.isfinite(n) for n in numbers):
        raise VolumeReadError(path, f"{label} holds a number that is not finite")
    return numbers


def _array(path: Path, group: Any, dataset_path: str, where: str, ndim: int) -> Any:
    """The zarr array of a level, with as many dimensions as there are axes."""
    import zarr

    with _zarr_problems(path, f"cannot open the array '{dataset_path}' of {where}"):
        try:
            node = group[dataset_path]
        except KeyError:
            raise VolumeReadError(
                path, f"the array '{dataset_path}' of {where} is missing"
            ) from None
    if not isinstance(node, zarr.Array):
        raise VolumeReadError(path, f"'{dataset_path}' of {where} is a group, not an array")
    if node.ndim != ndim:
        raise VolumeReadError(
            path,
            f"the array '{dataset_path}' has {node.ndim} dimensions, but the axes name {ndim}",
        )
    if min(node.shape) < 1:
        raise VolumeReadError(path, f"the array '{dataset_path}' has an axis of size 0")
    if np.dtype(node.dtype).kind not in "biuf":
        raise VolumeReadError(
            path, f"the array '{dataset_path}' holds {node.dtype}, not real numbers"
        )
    return node


def _check_order(path: Path, levels: Sequence[_Level], axes: Sequence[_Axis]) -> None:
    """The levels must go from the finest to the coarsest."""
    counts = [math.prod(level.sizes_xyz(axes)) for level in levels]
    for number in range(1, len(levels)):
        if counts[number] > counts[number - 1]:
            raise VolumeReadError(
                path,
                f"level {number} ('{levels[number].path}') has more voxels than level "
                f"{number - 1}: the levels must go from the finest to the coarsest",
            )


# --- options and the level --------------------------------------------------------------


def _whole(path: Path, name: str, value: Any) -> int:
    """A reader option that is a whole number of at least 0."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise VolumeReadError(path, f"option {name}={repr(value)[:40]} must be a whole number ≥ 0")
    return value


def _picks(path: Path, axes: Sequence[_Axis], **options: Any) -> dict[str, int]:
    """The ``time`` and ``channel`` options; other than 0 only where there is such an axis."""
    picks = {kind: _whole(path, kind, value) for kind, value in options.items()}
    for kind, pick in picks.items():
        if pick and not any(axis.kind == kind for axis in axes):
            raise VolumeReadError(path, f"option {kind}={pick}: the image has no {kind} axis")
    return picks


def _level_option(path: Path, value: Any, count: int, name: str = "level") -> int | None:
    """The ``level`` (or ``overview``) option; None (or ``"auto"``): chosen by the reader."""
    if value is None or value == "auto":
        return None
    level = _whole(path, name, value)
    if level >= count:
        raise VolumeReadError(
            path, f"option {name}={level}: the image has {count} level(s), 0 to {count - 1}"
        )
    return level


def _screen_level(levels: Sequence[_Level], axes: Sequence[_Axis]) -> int:
    """The coarsest level whose voxels (their median spacing) are no larger than a pixel of
    an image of :data:`SCREEN_PIXELS` on its shorter side showing the whole volume (its
    diagonal); 0 when that is not set."""
    pixels = SCREEN_PIXELS.get()
    if not pixels:
        return 0
    finest = levels[0]
    extent = np.asarray(finest.sizes_xyz(axes)) * np.asarray(finest.spacing_xyz(axes))
    pixel = float(np.linalg.norm(extent)) / pixels
    fine_enough = [
        number
        for number, level in enumerate(levels)
        if float(np.median(level.spacing_xyz(axes))) <= pixel * (1.0 + 1e-9)
    ]
    return max(fine_enough, default=0)


def _choose_level(
    path: Path,
    levels: Sequence[_Level],
    axes: Sequence[_Axis],
    asked: int | None,
    budget: int | None,
) -> tuple[int, str]:
    """The level to open and why, in words: ``asked``; else the coarsest one no finer than a
    pixel of the image it is drawn on (:func:`_screen_level`, when :data:`SCREEN_PIXELS` is
    set), or a coarser one if that does not fit the memory budget (:func:`_budget_level`)."""
    if asked is not None:
        return asked, f"level={asked} was asked for"
    first = _screen_level(levels, axes)
    chosen, reason = _budget_level(path, levels, axes, first, budget)
    if first and chosen == first:
        reason = (
            f"the coarsest level with voxels no larger than a pixel of a "
            f"{SCREEN_PIXELS.get():g}-pixel image, {reason}"
        )
    return chosen, reason


def _budget_level(
    path: Path, levels: Sequence[_Level], axes: Sequence[_Axis], first: int, budget: int | None
) -> tuple[int, str]:
    """Level ``first`` if it fits the memory ``budget``, else the finest coarser one that does
    (the coarsest when none does), with a warning when it is not ``first``."""
    if budget is None:
        unknown = "this platform does not tell its memory"
        return first, unknown if first else f"the finest level ({unknown})"
    sizes = [level.nbytes(axes) for level in levels]
    fitting = [number for number in range(first, len(levels)) if sizes[number] <= budget]
    within = f"the memory budget of {format_bytes(budget)}"
    if fitting and fitting[0] == first:
        return first, f"within {within}" if first else f"the finest level, within {within}"
    chosen = fitting[0] if fitting else len(levels) - 1

    def shown(number: int) -> str:
        dims = format_dims(levels[number].sizes_xyz(axes))
        return f"level {number} ({dims}, {format_bytes(sizes[number])})"

    if fitting:
        reason = f"the finest level within {within}"
        detail = f"{reason}; {shown(chosen - 1)} is larger"
    else:
        reason = f"the coarsest level, though none is within {within}"
        detail = reason
    warnings.warn(
        f"{path}: opening {shown(chosen)}, {detail} (--memory-budget SIZE or "
        f"{MEMORY_BUDGET_ENV} sets the budget, --level N picks a level)",
        VolumeReadWarning,
        stacklevel=4,
    )
    return chosen, reason


# --- reading a level ---------------------------------------------------------------------


def _read_level(
    path: Path,
    store: Any,
    level: _Level,
    axes: Sequence[_Axis],
    picks: dict[str, int],
    progress: Progress,
) -> np.ndarray:
    """The voxels ``[z, y, x]`` of one level, read :data:`SLAB_BYTES` of whole rows of chunks
    at a time (zarr decodes the chunks of one read in parallel; thin chunks cost a call
    each otherwise)."""
    index = _index(path, level, axes, picks)
    dtype = np.dtype(level.array.dtype).newbyteorder("=")  # zarr says "<u2": no copy later
    nx, ny, nz = level.sizes_xyz(axes)
    check_memory(path, (nz, ny, nx), dtype)
    chunk = _level_rule(path, store, level)
    out = np.empty((nz, ny, nx), dtype=dtype)
    stored = _stored_order(out, axes)
    first = next(number for number, axis in enumerate(axes) if axis.kind == "space")
    size, rows = level.shape[first], chunk[first]
    row_bytes = max(1, out.nbytes // max(size, 1)) * rows  # a row of chunks
    step = rows * max(1, SLAB_BYTES // row_bytes)  # whole rows of chunks, about SLAB_BYTES
    for start in range(0, size, step):
        index[first] = slice(start, min(start + step, size))
        with _zarr_problems(path, f"cannot read the array '{level.path}'"):
            stored[start : start + step] = level.array[tuple(index)]
        report(progress, min(start + step, size) / size)
    return out


def _level_rule(path: Path, store: Any, level: _Level) -> tuple[int, ...]:
    """Check that a chunk of ``level`` fits in memory and make ``store`` check its chunks'
    files against it; returns the chunk's shape (a shard's, where chunks are sharded)."""
    dtype = np.dtype(level.array.dtype)
    with _zarr_problems(path, f"cannot read the array '{level.path}'"):
        chunk = level.array.shards or level.array.chunks
        codec = _compressor(path, f"the array '{level.path}'", level.array.metadata.to_dict())
    try:
        check_memory(path, chunk, dtype)  # zarr decodes whole chunks
    except VolumeReadError as error:
        raise VolumeReadError(
            path, f"a chunk of the array '{level.path}': {error.problem}"
        ) from None
    chunk_bytes = math.prod(chunk) * dtype.itemsize
    count = math.prod(-(-n // c) for n, c in zip(level.shape, chunk, strict=True))
    if chunk_bytes < FINE_CHUNK_BYTES and count > MAX_FINE_CHUNKS:
        raise VolumeReadError(
            path,
            f"the array '{level.path}' is cut into {count:,} chunks of {format_bytes(chunk_bytes)}"
            f", too fine to read in time (chunks under {format_bytes(FINE_CHUNK_BYTES)} are "
            f"read at most {MAX_FINE_CHUNKS:,} to an array); write it again with chunks of "
            "64³ voxels or more (zarr, ome-zarr)",
        )
    store.rule = _ChunkRule(f"{level.path}/", chunk_bytes, codec)
    return chunk


def _index(path: Path, level: _Level, axes: Sequence[_Axis], picks: dict[str, int]) -> list[Any]:
    """The array index of the volume: every space axis whole, the picked time point and
    channel, index 0 of the other axes (which must have one entry)."""
    index: list[Any] = []
    for axis, size in zip(axes, level.shape, strict=True):
        if axis.kind == "space":
            index.append(slice(None))
            continue
        pick = picks.get(axis.kind, 0)
        if axis.kind == "other" and size != 1:
            raise VolumeReadError(
                path,
                f"the axis '{axis.name}' has {size} entries; besides space, time and channel "
                "axes only axes of one entry can be read",
            )
        if pick >= size:
            raise VolumeReadError(
                path, f"option {axis.kind}={pick}: the axis '{axis.name}' has {size} entries"
            )
        index.append(pick)
    return index


def _stored_order(out: np.ndarray, axes: Sequence[_Axis]) -> np.ndarray:
    """A view of ``out`` (``[z, y, x]``) with its space axes in the array's order."""
    names = [axis.name for axis in axes if axis.kind == "space"]
    target, target_names = (out, "zyx") if "z" in names else (out[0], "yx")
    return target.transpose([target_names.index(name) for name in names])


# --- geometry and metadata ---------------------------------------------------------------


def _unit(path: Path, axes: Sequence[_Axis]) -> tuple[str | None, list[float]]:
    """The short unit of the spacing and the factors (x, y, z) that bring every space axis to
    it: the x axis's unit. None (and factors 1) unless every space axis names a known unit."""
    units = {axis.name: axis.unit for axis in axes if axis.kind == "space"}
    if not all(units.values()):
        return None, [1.0, 1.0, 1.0]
    unknown = sorted({unit for unit in units.values() if unit not in _UNITS})
    if unknown:
        warnings.warn(
            f"{path}: unknown length unit {unknown[0][:40]!r}; the spacing is left unitless",
            VolumeReadWarning,
            stacklevel=4,
        )
        return None, [1.0, 1.0, 1.0]
    short, metres = _UNITS[units["x"]]
    ratios = [_UNITS[units.get(name, units["x"])][1] / metres for name in "xyz"]
    return short, [float(f"{ratio:.15g}") for ratio in ratios]  # 1e-3 / 1e-6: 1000, not 1000.0…2


def _metadata(
    axes: Sequence[_Axis],
    levels: Sequence[_Level],
    chosen: int,
    reason: str,
    picks: dict[str, int],
    zarr_format: int,
    unit: str | None,
) -> dict[str, Any]:
    metadata: dict[str, Any] = {
        "ome_zarr_version": _NGFF_VERSIONS[zarr_format],
        "ome_zarr_axes": [axis.name for axis in axes],
        LEVEL_KEY: chosen,
        "ome_zarr_level_reason": reason,
        LEVELS_KEY: [level.describe(axes) for level in levels],
    }
    for kind, pick in picks.items():
        if any(axis.kind == kind for axis in axes):
            metadata[f"ome_zarr_{kind}"] = pick
    if unit is not None:
        metadata["spacing_unit"] = unit
    return metadata


def _patient_axes(attributes: dict[str, Any]) -> dict[str, Any]:
    """``{PATIENT_AXES: rows}`` where ``volvis convert`` recorded the patient's axes (three
    rows of three finite numbers), else nothing."""
    recorded = attributes.get("volvis")
    rows = recorded.get("patient_axes") if isinstance(recorded, dict) else None
    try:
        axes = np.asarray(rows, dtype=np.float64)
    except (TypeError, ValueError):
        return {}
    if axes.shape != (3, 3) or not np.all(np.isfinite(axes)):
        return {}
    return {PATIENT_AXES: axes.tolist()}


def _holds_image(folder: Path) -> bool:
    """Whether a folder's group metadata mentions ``multiscales`` (the reader checks it)."""
    for name in ("zarr.json", ".zattrs"):
        file = folder / name
        try:
            if file.is_file() and file.stat().st_size <= HEADER_LIMIT_BYTES:
                return b'"multiscales"' in file.read_bytes()
        except OSError:
            return False
    return False


FORMAT = Format(
    key="omezarr",
    name="OME-Zarr",
    suffixes=SUFFIXES,
    description="OME-Zarr image folder (NGFF 0.4 or 0.5): a level in memory, finer ones in bricks",
    read=read_omezarr,
    options=("level", "time", "channel", "overview"),
    claims_folder=_holds_image,
)
