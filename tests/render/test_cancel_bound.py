"""Bands of rows sized to the frame: ordinary frames as before, costly ones polled often enough
to cancel promptly, absurd ones refused before anything is cast."""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest
from tests.render.helpers import blob_volume, constant_tf, settings_for

from volvis.model import (
    Camera,
    ImageSettings,
    RenderMode,
    RenderSettings,
    Sampling,
    Shading,
    TransferFunction2D,
    TriangleWidget,
    Volume,
)
from volvis.model.settings import MIN_STEP_VOXELS
from volvis.render import bands
from volvis.render.rays import ray_parameters

#: Cancel is asked for this long after the frame starts.
CANCEL_AFTER_S = 0.2
#: Generous bound on the time from asking to the frame stopping (a band takes ~40 ms idle).
CANCEL_BOUND_S = 1.0


def _bands_of(volume: Volume, settings, interactive: bool = False) -> list[tuple[int, int]]:
    k = settings.sampling.interactive_factor if interactive else 1
    image = settings.image
    rays = ray_parameters(volume, volume.data.shape, settings.camera, image.width, image.height)
    return bands.frame_bands(volume, settings, rays, k)


def _pig8_sized() -> Volume:
    """A volume of pig8's size and spacing (256×256×180, 2 mm: 403 voxels across)."""
    return Volume(np.zeros((180, 256, 256), dtype=np.uint8), spacing=(2.0, 2.0, 2.0))


def _costly_settings(volume: Volume, size: tuple[int, int], **fields):
    """The finest step, a transfer function that hides nothing (no block is skipped) and early
    termination off: every ray takes every sample of its chord."""
    return settings_for(
        volume,
        size=size,
        tf1d=constant_tf(0.02),
        sampling=Sampling(step_voxels=MIN_STEP_VOXELS, early_termination=1.0),
        **fields,
    )


WIDGET = TriangleWidget(intensity=100.0, radius=40.0, g_max=50.0)


@pytest.mark.parametrize("step", [0.5, 1.0])
@pytest.mark.parametrize(
    "fields",
    [
        {"mode": RenderMode.COMPOSITE},
        {"mode": RenderMode.COMPOSITE, "shading": Shading(enabled=True)},
        {"mode": RenderMode.TF2D, "tf2d": TransferFunction2D(widgets=(WIDGET,))},
        {"mode": RenderMode.ISOSURFACE, "shading": Shading(enabled=True)},
        {"mode": RenderMode.MIP},
        {"mode": RenderMode.SLICER},
    ],
    ids=["composite", "shaded", "tf2d", "isosurface", "mip", "slicer"],
)
@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_ordinary_frames_keep_twelve_bands_full_and_one_interactive(step, fields, projection):
    volume = _pig8_sized()
    image, sampling = ImageSettings(width=512, height=512), Sampling(step_voxels=step)
    camera = Camera(projection=projection)
    settings = RenderSettings(image=image, sampling=sampling, camera=camera, **fields)
    assert _bands_of(volume, settings) == bands.even_bands(512, bands.FULL_BANDS)
    assert _bands_of(volume, settings, interactive=True) == [(0, 171)]


@pytest.mark.parametrize("widgets", [0, 64])
def test_costly_frames_are_cut_into_bands_of_a_bounded_estimate(widgets):
    volume = blob_volume()
    mode = RenderMode.TF2D if widgets else RenderMode.COMPOSITE
    tf2d = TransferFunction2D(widgets=(WIDGET,) * widgets)
    settings = _costly_settings(volume, (1024, 768), camera=Camera(zoom=2.0), mode=mode, tf2d=tf2d)
    rays = ray_parameters(volume, volume.data.shape, settings.camera, 1024, 768)
    costs = bands.row_samples(volume, settings, rays, 1) * bands.sample_cost(settings)
    cut = _bands_of(volume, settings)
    assert cut[0][0] == 0 and cut[-1][1] == 768
    assert all(stop == start for (_, stop), (start, _) in itertools.pairwise(cut))
    assert len(cut) > bands.FULL_BANDS
    for start, stop in cut:
        assert costs[start:stop].sum() <= bands.BAND_COST + costs[stop - 1]
    if widgets:
        assert bands.sample_cost(settings) == 2.0 + 64 * bands.WIDGET_SAMPLE_COST


def test_a_frame_with_nothing_to_sample_keeps_its_bands():
    volume = blob_volume()
    settings = _costly_settings(volume, (1024, 768), camera=Camera(pan=(1e6, 0.0)))
    assert bands.frame_samples(volume, settings, 1) > 12 * bands.ORDINARY_BAND_COST
    assert _bands_of(volume, settings) == bands.even_bands(768, bands.FULL_BANDS)


def test_the_closed_form_estimate_is_the_chords_of_a_volume_inside_the_image():
    volume = blob_volume()
    settings = _costly_settings(volume, (320, 240), camera=Camera.from_angles(30.0, 20.0, zoom=0.7))
    rays = ray_parameters(volume, volume.data.shape, settings.camera, 320, 240)
    chords = bands.row_samples(volume, settings, rays, 1).sum()
    assert bands.frame_samples(volume, settings, 1) == pytest.approx(chords, rel=0.02)


@pytest.mark.parametrize("zoom", [0.7, 2.0])
@pytest.mark.parametrize("projection", ["orthographic", "perspective"])
def test_the_estimate_is_the_samples_a_frame_takes_when_it_skips_nothing(engine, zoom, projection):
    volume = blob_volume()
    camera = Camera.from_angles(30.0, 20.0, zoom=zoom, projection=projection)
    settings = _costly_settings(volume, (64, 48), camera=camera)
    settings = settings.model_copy(
        update={"sampling": Sampling(step_voxels=0.25, early_termination=1.0)}
    )
    rays = ray_parameters(volume, volume.data.shape, camera, 64, 48)
    estimate = bands.row_samples(volume, settings, rays, 1).sum()
    taken = engine.render(volume, settings).samples
    assert taken == pytest.approx(estimate, rel=0.05)


def test_banding_does_not_change_the_image(engine, monkeypatch):
    volume = blob_volume()
    settings = _costly_settings(volume, (40, 30), mode=RenderMode.COMPOSITE)
    ordinary = engine.render(volume, settings)
    monkeypatch.setattr(bands, "ORDINARY_BAND_COST", 0)
    monkeypatch.setattr(bands, "BAND_COST", 1000)
    fractions: list[float] = []
    costly = engine.render(volume, settings, progress=fractions.append)
    assert len(fractions) > bands.FULL_BANDS
    np.testing.assert_array_equal(costly.image, ordinary.image)
    assert costly.samples == ordinary.samples


def test_cancel_at_the_finest_step_arrives_within_a_bound(engine):
    volume = blob_volume()
    settings = _costly_settings(volume, (2048, 2048), camera=Camera(zoom=2.0))
    engine.render(volume, settings.model_copy(update={"image": ImageSettings(width=8, height=8)}))
    bands_done: list[float] = []
    start = time.perf_counter()

    def cancel() -> bool:
        return time.perf_counter() - start > CANCEL_AFTER_S

    with pytest.raises(engine.RenderCancelled):
        engine.render(volume, settings, cancel=cancel, progress=bands_done.append)
    latency_s = time.perf_counter() - start - CANCEL_AFTER_S
    assert bands_done, "the frame was cancelled before its first band"
    assert bands_done[-1] < 0.5, "the frame was nearly done: it is too cheap to test cancelling"
    assert latency_s < CANCEL_BOUND_S


def test_an_absurd_frame_is_refused_before_anything_is_cast(engine):
    volume = blob_volume()
    settings = _costly_settings(volume, (16384, 16384), camera=Camera(zoom=4.0))
    polls: list[bool] = []

    def cancel() -> bool:
        polls.append(True)
        return False

    with pytest.raises(bands.FrameTooCostly) as error:
        engine.render(volume, settings, cancel=cancel)
    assert not polls
    message = str(error.value)
    assert "sampling.step_voxels" in message and "image.width" in message
    assert f"{bands.MAX_FRAME_SAMPLES:.3g}" in message
