"""Gradients worked out at each sample (``sampling.LIVE_GRADIENT``) give the frames of the
gradient volume, bit for bit, in every technique that reads gradients and every voxel type; a
volume whose gradient volume would not fit the memory budget, and a pyramid's levels, use
them."""

from __future__ import annotations

import numpy as np
import pytest
from tests.render.helpers import BEHIND, TURNED, blob_volume, settings_for

from volvis.model import (
    IsoSurface,
    RenderMode,
    Shading,
    TransferFunction2D,
    TriangleWidget,
    Volume,
)
from volvis.model.memory import MEMORY_BUDGET_BYTES
from volvis.render import derived, registry, render


def _volume(dtype: str) -> Volume:
    """The blob in ``dtype`` (uint16: the int16 one shifted to 0 … 4000)."""
    shape, spacing = (18, 22, 26), (0.8, 1.0, 1.3)
    if dtype != "uint16":
        return blob_volume(dtype, shape_zyx=shape, spacing=spacing)
    data = blob_volume("int16", shape_zyx=shape).data.astype(np.int32) + 1000
    return Volume(data.astype(np.uint16), spacing=spacing)


def _live(monkeypatch, live: bool) -> None:
    for module in (derived, registry):
        monkeypatch.setattr(module, "live_gradients", lambda _volume: live)


@pytest.mark.parametrize("dtype", ["uint8", "int16", "uint16", "float32"])
@pytest.mark.parametrize("mode", [RenderMode.COMPOSITE, RenderMode.TF2D, RenderMode.ISOSURFACE])
def test_live_gradients_give_the_frames_of_the_gradient_volume(monkeypatch, dtype, mode):
    volume = _volume(dtype)
    low, high = volume.value_range
    fields = {"shading": Shading(enabled=True)}
    if mode is RenderMode.TF2D:
        widget = TriangleWidget(
            intensity=low + 0.6 * (high - low),
            radius=0.3 * (high - low),
            g_max=0.3 * (high - low),
            color=(1.0, 0.6, 0.3),
            opacity=0.4,
        )
        fields["tf2d"] = TransferFunction2D(widgets=(widget,))  # fmt: skip
    if mode is RenderMode.ISOSURFACE:
        fields["isosurface"] = IsoSurface(value=low + 0.45 * (high - low))
    for camera in (TURNED, BEHIND):
        settings = settings_for(volume, (36, 28), mode=mode, camera=camera, **fields)
        _live(monkeypatch, False)
        stored = render(volume, settings).image
        _live(monkeypatch, True)
        fresh = _volume(dtype)
        live = render(fresh, settings).image
        assert not fresh.has_gradient  # nothing stored
        assert np.abs(live - stored).max() <= 1e-6
        assert np.abs(stored - settings.image.background).max() > 0.05  # something shows


def test_a_gradient_volume_beyond_the_budget_is_worked_out_instead():
    volume = blob_volume("uint8", shape_zyx=(18, 22, 26))
    token = MEMORY_BUDGET_BYTES.set(volume.nbytes * 10)  # the gradient needs 16 bytes a voxel
    try:
        assert derived.live_gradients(volume)
        settings = settings_for(volume, (24, 20), shading=Shading(enabled=True))
        render(volume, settings)
        assert not volume.has_gradient
    finally:
        MEMORY_BUDGET_BYTES.reset(token)
    token = MEMORY_BUDGET_BYTES.set(volume.nbytes * 40)
    try:
        assert not derived.live_gradients(volume)
    finally:
        MEMORY_BUDGET_BYTES.reset(token)
