"""Writers of small OME-Zarr stores (NGFF 0.4 on zarr v2, NGFF 0.5 on zarr v3), with zarr
alone, following the NGFF specification: the stores the OME-Zarr reader tests read."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import zarr

#: Axis types by axis name.
AXIS_TYPES = {"t": "time", "c": "channel", "z": "space", "y": "space", "x": "space"}


def pyramid(data: np.ndarray, axes: str, levels: int) -> list[np.ndarray]:
    """``data`` and its 2× downsampled versions (every other voxel along the space axes)."""
    step = tuple(slice(None, None, 2) if AXIS_TYPES[a] == "space" else slice(None) for a in axes)
    arrays = [data]
    for _ in range(levels - 1):
        arrays.append(np.ascontiguousarray(arrays[-1][step]))
    return arrays


def write_ngff(
    folder: Path,
    data: np.ndarray,
    *,
    ngff: str = "0.5",
    axes: str = "zyx",
    levels: int = 3,
    scale: tuple[float, ...] | None = None,
    translation: tuple[float, ...] | None = None,
    unit: str | None = "micrometer",
    chunks: tuple[int, ...] | None = None,
    compressor: Any = "default",
    overall_scale: tuple[float, ...] | None = None,
) -> Path:
    """An OME-Zarr image group of ``data`` (its dims named by ``axes``) with ``levels`` levels.

    Parameters
    ----------
    scale, translation
        Of level 0, one number per axis; each further level doubles the space axes' scale.
    compressor
        A zarr v3 codec (0.5) or numcodecs codec (0.4); ``"default"``: zarr's default; None:
        uncompressed.
    overall_scale
        The multiscale-wide scale, when given.
    """
    zarr_format = 3 if ngff == "0.5" else 2
    group = zarr.open_group(folder, mode="w", zarr_format=zarr_format)
    scale = tuple(scale or (1.0,) * len(axes))
    datasets = []
    for number, array in enumerate(pyramid(data, axes, levels)):
        factor = [2.0**number if AXIS_TYPES[a] == "space" else 1.0 for a in axes]
        transformations: list[dict[str, Any]] = [
            {"type": "scale", "scale": [s * f for s, f in zip(scale, factor, strict=True)]}
        ]
        if translation is not None:
            transformations.append({"type": "translation", "translation": list(translation)})
        datasets.append({"path": str(number), "coordinateTransformations": transformations})
        options = {} if compressor == "default" else {"compressors": compressor}
        stored = group.create_array(
            str(number),
            shape=array.shape,
            dtype=array.dtype,
            chunks=chunks or tuple(min(4, s) for s in array.shape),
            **options,
        )
        stored[...] = array
    multiscale: dict[str, Any] = {
        "name": folder.stem,
        "axes": [axis_entry(a, unit) for a in axes],
        "datasets": datasets,
    }
    if overall_scale is not None:
        multiscale["coordinateTransformations"] = [{"type": "scale", "scale": list(overall_scale)}]
    set_multiscale(folder, multiscale, ngff)
    return folder


def axis_entry(name: str, unit: str | None) -> dict[str, Any]:
    entry: dict[str, Any] = {"name": name, "type": AXIS_TYPES[name]}
    if unit is not None and AXIS_TYPES[name] == "space":
        entry["unit"] = unit
    return entry


def set_multiscale(folder: Path, multiscale: dict[str, Any], ngff: str = "0.5") -> None:
    """Write ``multiscale`` as the group's only multiscale, as NGFF ``ngff`` places it."""
    if ngff == "0.5":
        path = folder / "zarr.json"
        document = json.loads(path.read_text())
        document["attributes"] = {"ome": {"version": "0.5", "multiscales": [multiscale]}}
    else:
        path = folder / ".zattrs"
        document = {"multiscales": [{"version": "0.4", **multiscale}]}
    path.write_text(json.dumps(document, indent=2))


def multiscale_of(folder: Path) -> dict[str, Any]:
    """The first multiscale of a store written by :func:`write_ngff`."""
    if (folder / "zarr.json").exists():
        return json.loads((folder / "zarr.json").read_text())["attributes"]["ome"]["multiscales"][0]
    return json.loads((folder / ".zattrs").read_text())["multiscales"][0]
