"""The engine's contract beyond pixels: registry, result fields, progress and cancellation."""

from __future__ import annotations

import dataclasses
import itertools
import types

import numpy as np
import pytest
from tests.render.helpers import blob_volume, settings_for

from volvis.model import ImageSettings, RenderMode, RenderSettings, Shading, Volume


def test_rgba8_rounds_like_numpy_at_every_half_step_and_clips_out_of_range_values(engine):
    halves = ((np.arange(256) + 0.5) / 255.0).astype(np.float32)
    values = np.concatenate(
        [
            halves,
            np.nextafter(halves, np.float32(0.0)),
            np.nextafter(halves, np.float32(1.0)),
            np.array([-2.0, -1e-9, 0.0, 1.0, 1.0 + 1e-6, 3.0], dtype=np.float32),
            np.random.default_rng(0).random(3 * 97, dtype=np.float32),
        ]
    )
    image = np.resize(values, (7, values.size // 21 + 1, 3)).astype(np.float32)
    result = engine.RenderResult(image, None, elapsed_s=0.0, samples=0, interactive_factor=1)
    expected = np.rint(np.clip(image, 0.0, 1.0) * np.float32(255.0)).astype(np.uint8)
    rgba = result.rgba8()
    np.testing.assert_array_equal(rgba[..., :3], expected)
    assert np.all(rgba[..., 3] == 255)


def test_every_mode_has_a_registry_entry_and_a_reference_implementation(engine):
    from tests.render.reference import _MODES as REFERENCE_MODES

    assert set(engine.MODES) == set(RenderMode)
    assert set(REFERENCE_MODES) == set(RenderMode)


def test_every_entry_names_settings_sections_that_exist(engine):
    sections = set(RenderSettings.model_fields) - {"mode", "camera", "image"}
    for mode, entry in engine.MODES.items():
        assert entry.label, mode
        assert entry.sections <= sections, mode
        assert entry.uses_grey_window == ("window" in entry.sections)
    labels = [entry.label for entry in engine.MODES.values()]
    assert len(set(labels)) == len(labels)


@pytest.mark.parametrize("mode", list(RenderMode))
@pytest.mark.parametrize("shaded", [False, True])
def test_a_frame_computes_the_gradient_exactly_when_its_entry_says_it_reads_it(
    engine, mode, shaded
):
    volume = blob_volume()
    settings = RenderSettings(
        mode=mode, image=ImageSettings(width=12, height=10), shading=Shading(enabled=shaded)
    )
    engine.render(volume, settings)
    assert volume.has_gradient == engine.MODES[mode].reads_gradient(settings)
    assert engine.registry.reads_gradient(settings) == volume.has_gradient


def test_result_carries_image_rgba8_samples_and_factor(engine):
    volume = blob_volume()
    settings = settings_for(volume, mode=RenderMode.MIP)
    result = engine.render(volume, settings)
    assert result.image.dtype == np.float32
    assert result.image.shape == (24, 32, 3)
    assert result.image.min() >= 0.0 and result.image.max() <= 1.0
    rgba = result.rgba8()
    assert rgba.dtype == np.uint8 and rgba.shape == (24, 32, 4)
    np.testing.assert_array_equal(rgba[..., :3], np.round(result.image * 255.0).astype(np.uint8))
    assert np.all(rgba[..., 3] == 255)
    assert result.samples > 0 and result.elapsed_s >= 0.0
    assert result.interactive_factor == 1
    quick = engine.render(volume, settings, interactive=True)
    assert quick.interactive_factor == settings.sampling.interactive_factor
    assert quick.samples < result.samples


def test_progress_rises_to_one(engine):
    volume = blob_volume()
    fractions: list[float] = []
    engine.render(volume, settings_for(volume), progress=fractions.append)
    assert fractions, "progress was never reported"
    assert all(b > a for a, b in itertools.pairwise(fractions))
    assert fractions[0] > 0.0 and fractions[-1] == pytest.approx(1.0)


def test_cancel_raises_render_cancelled(engine):
    volume = blob_volume()
    polls: list[int] = []

    def cancel() -> bool:
        polls.append(1)
        return len(polls) >= 2

    with pytest.raises(engine.RenderCancelled):
        engine.render(volume, settings_for(volume), cancel=cancel)
    assert len(polls) == 2, "render must stop at the first poll that says cancel"


def test_kernel_ready_says_whether_the_modes_kernel_is_loaded_for_the_voxel_type(
    engine, monkeypatch
):
    volume = blob_volume()
    settings = settings_for(volume, mode=RenderMode.MIP)
    engine.render(volume, settings)
    assert engine.kernel_ready(volume, settings)

    unloaded = types.SimpleNamespace(signatures=[])
    entry = engine.MODES[RenderMode.MIP]
    monkeypatch.setitem(engine.MODES, RenderMode.MIP, dataclasses.replace(entry, kernel=unloaded))
    assert not engine.kernel_ready(volume, settings)


@pytest.mark.parametrize(
    ("voxel_type", "kernel_type"),
    [("int8", "int16"), ("int32", "float64"), ("uint32", "float64"), ("uint16", "uint16")],
)
def test_rare_voxel_types_are_read_exactly_by_a_wider_types_kernel(engine, voxel_type, kernel_type):
    from volvis.render.derived import KERNEL_DTYPES, kernel_data, kernel_dtype

    info = np.iinfo(voxel_type)
    values = np.linspace(info.min, info.max, 4 * 5 * 6).round().astype(voxel_type)
    volume = Volume(values.reshape(4, 5, 6))
    assert kernel_dtype(volume.data.dtype) == np.dtype(kernel_type) in KERNEL_DTYPES
    data = kernel_data(volume)
    assert data.dtype == np.dtype(kernel_type) and not data.flags.writeable
    np.testing.assert_array_equal(data.astype(np.float64), volume.data.astype(np.float64))


def test_a_rare_voxel_type_renders_as_its_values_in_the_wider_type(engine):
    blob = blob_volume(dtype="int8")
    wide = Volume(blob.data.astype(np.int16), spacing=blob.spacing)
    for mode in (RenderMode.MIP, RenderMode.COMPOSITE):
        settings = settings_for(blob, mode=mode)
        np.testing.assert_array_equal(
            engine.render(blob, settings).image, engine.render(wide, settings).image
        )


def test_kernel_ready_asks_for_the_front_half_s_kernel_and_the_slicer_s_for_caps(
    engine, monkeypatch
):
    from volvis.model.settings import CapStyle, Clip, ClipPlane, CutPlane, FrontHalf

    volume = blob_volume()
    centre = tuple((n - 1) / 2.0 for n in volume.shape_xyz)
    cut = CutPlane(point_xyz=centre, normal_xyz=(0.0, 0.0, 1.0), front=FrontHalf(mode="mip"))
    settings = settings_for(volume, mode=RenderMode.COMPOSITE, clip=Clip(cut=cut))
    engine.render(volume, settings)
    assert engine.kernel_ready(volume, settings)
    unloaded = types.SimpleNamespace(signatures=[])
    for mode in (RenderMode.MIP, RenderMode.SLICER):
        entry = engine.MODES[mode]
        monkeypatch.setitem(engine.MODES, mode, dataclasses.replace(entry, kernel=unloaded))
    assert not engine.kernel_ready(volume, settings), "the front half's MIP is not loaded"
    monkeypatch.setattr("volvis.render.engine.slice_kernel", unloaded)
    plane = ClipPlane(point_xyz=centre, normal_xyz=(0.0, 0.0, -1.0))
    capped = settings_for(
        volume, mode=RenderMode.COMPOSITE, clip=Clip(planes=(plane,), cap=CapStyle.GREY)
    )
    assert not engine.kernel_ready(volume, capped), "caps need the slicer's kernel"
    open_cut = capped.model_copy(update={"clip": Clip(planes=(plane,))})
    assert engine.kernel_ready(volume, open_cut)
