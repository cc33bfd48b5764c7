"""The depth pre-pass (``volvis.render.ray_starts``): conservative, and it never changes a pixel."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from tests.render.helpers import blob_volume

from volvis.model import (
    Camera,
    ControlPoint,
    ImageSettings,
    IsoSurface,
    RenderMode,
    RenderSettings,
    Sampling,
    TransferFunction1D,
    TransferFunction2D,
    TriangleWidget,
)
from volvis.render import engine
from volvis.render.ray_starts import ray_starts
from volvis.render.rays import ray_parameters

SHAPE_ZYX = (40, 48, 56)

CAMERAS = {
    "front": Camera(),
    "turned": Camera().rotated((0.3, 1.0, 0.2), 37.0).rotated((1.0, 0.0, 0.0), -25.0),
    "zoomed-panned": Camera(zoom=2.5, pan=(0.2, -0.3)).rotated((0.0, 1.0, 0.0), 120.0),
    "perspective": Camera(projection="perspective", fov_deg=40.0).rotated((1.0, 1.0, 0.0), 30.0),
    "perspective-close": Camera(projection="perspective", fov_deg=70.0, zoom=4.0).rotated(
        (0.0, 1.0, 0.3), 200.0
    ),
    # So wide a view puts the eye inside the volume (0.09 of the diagonal from its centre).
    "eye-inside": Camera(projection="perspective", fov_deg=160.0).rotated((1.0, 0.2, 0.0), 65.0),
}


def _settings(volume, mode: RenderMode, camera: Camera, shaded: bool) -> RenderSettings:
    low, high = volume.value_range
    tf1d = TransferFunction1D(
        points=(
            ControlPoint(value=low + 0.35 * (high - low), r=1.0, g=0.6, b=0.3, a=0.0),
            ControlPoint(value=high, r=1.0, g=1.0, b=0.9, a=0.6),
        )
    )
    widget = TriangleWidget.template(high, volume.max_gradient, intensity=0.55 * high)
    return RenderSettings.for_volume(
        volume,
        mode=mode,
        camera=camera,
        image=ImageSettings(width=48, height=40),
        sampling=Sampling(step_voxels=0.7, interactive_factor=3),
        tf1d=tf1d,
        tf2d=TransferFunction2D(widgets=(widget,)),
        isosurface=IsoSurface(value=0.5 * high),
        shading={"enabled": shaded},
    )


@pytest.mark.parametrize("camera", CAMERAS, ids=str)
@pytest.mark.parametrize(
    ("mode", "shaded"),
    [(RenderMode.COMPOSITE, False), (RenderMode.TF2D, True), (RenderMode.ISOSURFACE, True)],
)
@pytest.mark.parametrize("interactive", [False, True])
@pytest.mark.parametrize(
    "spacing", [(1.0, 1.0, 1.0), (0.7, 1.0, 1.6)], ids=["cubic", "anisotropic"]
)
def test_starting_rays_at_their_first_block_changes_no_pixel(
    monkeypatch, camera, mode, shaded, interactive, spacing
):
    volume = blob_volume(shape_zyx=SHAPE_ZYX, spacing=spacing)
    settings = _settings(volume, mode, CAMERAS[camera], shaded)
    with_starts = engine.render(volume, settings, interactive=interactive)
    entry = engine.MODES[mode]
    assert entry.start_blocks is not None
    monkeypatch.setitem(engine.MODES, mode, dataclasses.replace(entry, start_blocks=None))
    walked = engine.render(volume, settings, interactive=interactive)
    assert np.array_equal(with_starts.image, walked.image)
    assert with_starts.samples == walked.samples
    assert with_starts.samples > 0


def _vec(rays: np.ndarray, name: str) -> np.ndarray:
    """Field ``name`` of the ``RAYS`` record as a float64 (x, y, z) array."""
    return np.array(rays[0][name].tolist())


def _python_rays(rays: np.ndarray, rows: np.ndarray, cols: np.ndarray):
    """Index-space origins, directions and unit world directions of the pixels (as the kernels)."""
    origin = (
        _vec(rays, "origin")
        + cols[:, None] * _vec(rays, "origin_per_column")
        + rows[:, None] * _vec(rays, "origin_per_row")
    )
    direction = (
        _vec(rays, "direction")
        + cols[:, None] * _vec(rays, "direction_per_column")
        + rows[:, None] * _vec(rays, "direction_per_row")
    )
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    scale = _vec(rays, "inverse_spacing")
    return origin * scale + _vec(rays, "centre_index"), direction * scale


def _first_block_t(blocks, shift, shape_zyx, rays, rows, cols) -> np.ndarray:
    """Smallest t (brute force, fine steps) at which each pixel's ray lies in a block of
    ``blocks`` that must be sampled (0), inside the box of voxel centres; inf if none."""
    n_xyz = np.asarray(shape_zyx[::-1], dtype=np.float64)
    t = np.arange(-120.0, 200.0, 0.04)
    t_min = float(rays[0]["t_min"])
    t = t[t >= t_min] if math.isfinite(t_min) else t
    first = np.full(len(rows), np.inf)
    for chunk in range(0, len(rows), 32):
        part = slice(chunk, chunk + 32)
        origin, direction = _python_rays(rays, rows[part], cols[part])
        points = origin[:, None, :] + t[None, :, None] * direction[:, None, :]
        inside = np.all((points >= 0.0) & (points <= n_xyz - 1.0), axis=2)
        cells = np.minimum(np.clip(points, 0.0, n_xyz - 1.0).astype(int), (n_xyz - 2).astype(int))
        block = cells >> shift
        hit = inside & (blocks[block[..., 2], block[..., 1], block[..., 0]] == 0)
        first[part] = np.where(hit.any(axis=1), t[np.argmax(hit, axis=1)], np.inf)
    return first


@pytest.mark.parametrize("camera", CAMERAS, ids=str)
@pytest.mark.parametrize("k", [1, 3])
@pytest.mark.parametrize(
    "spacing", [(1.0, 1.0, 1.0), (0.7, 1.0, 1.6)], ids=["cubic", "anisotropic"]
)
def test_no_block_to_sample_lies_before_a_rays_start(camera, k, spacing):
    rng = np.random.default_rng(7)
    volume = blob_volume(shape_zyx=SHAPE_ZYX, spacing=spacing)
    shift = 3
    grid = [-(-(n - 1) // (1 << shift)) for n in SHAPE_ZYX]
    blocks = (rng.random(grid) > 0.12).astype(np.uint8)
    width, height = 30, 22
    rays = ray_parameters(volume, SHAPE_ZYX, CAMERAS[camera], width, height)
    starts = ray_starts(blocks, shift, SHAPE_ZYX, rays, k, width, height)
    assert starts.shape == (-(-height // k), -(-width // k))
    slot_rows, slot_cols = np.indices(starts.shape)
    rows = np.minimum(slot_rows * k + k // 2, height - 1).ravel()
    cols = np.minimum(slot_cols * k + k // 2, width - 1).ravel()
    first = _first_block_t(blocks, shift, SHAPE_ZYX, rays, rows, cols)
    assert np.isfinite(first).any()
    assert np.all(starts.ravel() <= first + 1e-9)
    # The pass is worth having: rays that meet no block to sample are told so (unless the eye is
    # inside the volume, where the blocks around it, partly behind the eye, cover every slot).
    if np.isinf(first).any() and camera != "eye-inside":
        assert np.isinf(starts.ravel()[np.isinf(first)]).any()
