"""Coarser levels of detail of a volume in memory, for the frames shown while the user drags.

About this technique: level L holds one voxel per block of ``2**L`` × ``2**L`` × ``2**L`` voxels
(the last voxel of an axis repeated where its length is not a multiple): their mean, or their
maximum (MIP) or minimum (MinIP), halved L times (``volvis.analysis.downsample``), so that a
thin bright vessel stays as bright while the view turns. A k × k block frame casts one ray per k
pixels, so voxels up to k pixels wide on screen lose nothing it would show:
:func:`interactive_level` picks the coarsest level whose voxels are no wider than that (at most
:data:`MAX_LEVEL`), and such a frame reads 8 or 64 times fewer voxels, which fit the caches a
full-resolution volume seen along its slowest axis does not.

A level is a :class:`~volvis.model.Volume` that keeps the fine volume's spacing, so every
per-voxel quantity of the settings (the step in voxels, the opacity per voxel step that the
baked tables correct) means what it means at full resolution: the frame looks the same, only
coarser. Its geometry comes from the fine frame's rays, moved into its index space
(:func:`at_level`); where a coarse voxel sits is where its block's centre is. Levels are built
on first use and kept as long as the volume lives (``derived``). Full frames always read the
full resolution.
"""

from __future__ import annotations

import math

import numpy as np

from volvis.analysis.downsample import Reduction, halve
from volvis.model.settings import RenderSettings
from volvis.model.volume import Volume
from volvis.render.derived import derived, kernel_data

#: Coarsest level used: blocks of 4 × 4 × 4 voxels.
MAX_LEVEL = 2
#: A level is used only while every axis keeps at least this many voxels.
MIN_LEVEL_VOXELS = 8


def interactive_level(volume: Volume, settings: RenderSettings, k: int) -> int:
    """The level of a frame of k × k blocks: the largest L ≤ :data:`MAX_LEVEL` whose voxels
    (``2**L`` times the median spacing: a CT's thick slices do not hold back its fine rows and
    columns) are at most k pixels wide at the volume's centre, and that keeps every axis at
    least :data:`MIN_LEVEL_VOXELS` long; 0 for a full frame."""
    if k <= 1:
        return 0
    camera, image = settings.camera, settings.image
    pixel_world = volume.diagonal / (camera.zoom * min(image.width, image.height))
    voxels_per_block = k * pixel_world / float(np.median(volume.spacing))
    level = min(MAX_LEVEL, max(0, math.floor(math.log2(voxels_per_block))))
    while level > 0 and min(volume.data.shape) < MIN_LEVEL_VOXELS << level:
        level -= 1
    return level


def detail_label(level: int, shape_zyx: tuple[int, ...]) -> str:
    """What a frame at level ``level`` of a volume of ``shape_zyx`` reads, for a status line
    (``"level 2: 128×128×34 voxels"``); empty at full resolution."""
    if level == 0:
        return ""
    size = 1 << level
    x, y, z = (-(-n // size) for n in shape_zyx[::-1])
    return f"level {level}: {x}×{y}×{z} voxels"


def level_volume(volume: Volume, level: int, reduction: Reduction) -> Volume:
    """Level ``level`` of ``volume`` (itself at 0), built from the level below on first use."""
    if level == 0:
        return volume
    finer = level_volume(volume, level - 1, reduction)
    return derived(volume, f"level{level}-{reduction.value}", lambda: _halved(finer, reduction))


def _halved(volume: Volume, reduction: Reduction) -> Volume:
    """``volume`` at half the resolution along every axis, with the same spacing (see the
    module notes)."""
    data = halve(kernel_data(volume), reduction)
    return Volume(data=data, spacing=volume.spacing, origin=volume.origin, name=volume.name)


def at_level(rays: np.ndarray, level: int) -> np.ndarray:
    """The rays of a fine frame (a ``RAYS`` array) in the index space of level ``level``.

    A fine index ``i`` is ``f·j + (f − 1)/2`` at level index ``j`` (``f = 2**level``: a coarse
    voxel sits at its block's centre): :func:`on_grid` with that factor and shift. The fine box
    reaches ``(f − 1)/(2f)`` of a voxel beyond the level's grid, where samples repeat its edge
    voxels (the start maps' edge blocks reach as far: ``ray_starts``).
    """
    factor = float(1 << level)
    return on_grid(rays, (factor,) * 3, ((factor - 1.0) / 2.0,) * 3)


def on_grid(
    rays: np.ndarray, factor_xyz: tuple[float, ...], shift_xyz: tuple[float, ...]
) -> np.ndarray:
    """``rays`` (a ``RAYS`` array) moved to another grid of the same space, whose index ``j``
    is at ``i = factor·j + shift`` of theirs, per axis.

    Index-space scales divide by the factor, positions map by ``j = (i − shift) / factor`` and a
    plane row ``(a, b, c, d)`` becomes ``(factor·a, …, d + Σ shift·a)``; world quantities stay.
    """
    out = rays.copy()
    ray = out[0]
    for axis, factor, shift in zip("xyz", factor_xyz, shift_xyz, strict=True):
        ray["inverse_spacing"][axis] /= factor
        for name in ("centre_index", "box_lower", "box_upper"):
            ray[name][axis] = (ray[name][axis] - shift) / factor
    planes = ray["planes"]
    planes[:, 3] += planes[:, :3] @ np.asarray(shift_xyz, dtype=np.float64)
    planes[:, :3] *= np.asarray(factor_xyz, dtype=np.float64)
    out.flags.writeable = False
    return out
