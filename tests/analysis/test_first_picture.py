"""A volume's first picture: which way up it stands, its first transfer functions and view."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from tests.conftest import shared_folder

from volvis.analysis.auto_tf import auto_tf1d
from volvis.analysis.materials import border_value, split_background, volume_materials
from volvis.analysis.presets import (
    CT_SHADING,
    FIRST_CT,
    FIRST_CT_2D,
    built_in,
    transfer_function,
    transfer_function_2d,
)
from volvis.analysis.upright import mass_shift_y, stands_on_first_row
from volvis.document import first_settings
from volvis.interaction.views import SCAN_VIEW_UPRIGHT, anterior_view, first_view
from volvis.io import read_volume
from volvis.model import Camera, RenderMode, RenderSettings, Volume
from volvis.model.camera import SCAN_VIEW
from volvis.model.settings import ImageSettings
from volvis.model.volume import PATIENT_AXES

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"


def potted(base_at_first_row: bool) -> Volume:
    """A 'plant' in air: a heavy block (the pot) at one end of y, a thin stem up from it."""
    data = np.zeros((20, 40, 20), dtype=np.uint8)
    data[4:16, 2:12, 4:16] = 200  # the pot, y 2..11
    data[9:11, 12:36, 9:11] = 120  # the stem, y 12..35
    return Volume(data if base_at_first_row else data[:, ::-1, :].copy(), name="plant")


def test_an_object_stands_on_the_end_that_holds_its_mass():
    assert mass_shift_y(potted(True)) < -0.5
    assert stands_on_first_row(potted(True))
    assert not stands_on_first_row(potted(False))
    assert first_view(potted(True)) == SCAN_VIEW_UPRIGHT
    assert first_view(potted(False)) == SCAN_VIEW


def test_without_a_background_there_is_no_object_to_stand():
    filled = np.random.default_rng(3).integers(90, 110, (12, 12, 12)).astype(np.uint8)
    assert mass_shift_y(Volume(filled)) is None
    assert first_view(Volume(filled)) == SCAN_VIEW


def embedded() -> Volume:
    """A dense 'tooth' in a medium of 80 that fills the box, with a 'pulp' of 20 in it."""
    data = np.full((28, 28, 28), 80, dtype=np.uint8)
    data[5:23, 5:23, 5:23] = 200
    data[10:18, 10:18, 10:18] = 20
    return Volume(data, name="tooth")


def test_the_medium_around_an_object_is_its_background():
    volume = embedded()
    assert border_value(volume) == 80.0
    materials = volume_materials(volume)
    counts = np.zeros(1)
    assert split_background(materials, counts) == (None, materials), "lowest is not largest"
    background, rest = split_background(materials, counts, border_value(volume))
    assert background is not None and background.low <= 80 < background.high
    assert [round(m.value) for m in rest] == pytest.approx([20, 200], abs=3)
    opacity = auto_tf1d(volume).evaluate(np.array([80.0, 200.0]))[:, 3]
    assert opacity[0] == 0.0 and opacity[1] > 0.0, "the medium is transparent, the tooth not"


def ct_volume(patient_axes: list[list[float]] | None) -> Volume:
    """A small CT in HU: a bone block in soft tissue in air."""
    data = np.full((16, 16, 16), -1000, dtype=np.int16)
    data[3:13, 3:13, 3:13] = 40
    data[6:10, 6:10, 6:10] = 900
    metadata = {"modality": "CT"} | ({PATIENT_AXES: patient_axes} if patient_axes else {})
    return Volume(data, name="ct", metadata=metadata)


#: Sagittal slices: x runs to the patient's posterior, y to inferior, z (their normal) to the
#: patient's right.
SAGITTAL = [[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]]


@pytest.mark.parametrize("axes", [np.eye(3).tolist(), SAGITTAL])
def test_a_ct_faces_the_patient_with_the_head_up(axes):
    volume = ct_volume(axes)
    right, up, view = Camera(rotation=first_view(volume)).basis()
    patient = np.asarray(axes).T  # world vector -> LPS
    np.testing.assert_allclose(patient @ view, [0, 1, 0], atol=1e-12)  # looking posterior
    np.testing.assert_allclose(patient @ up, [0, 0, 1], atol=1e-12)  # head up
    np.testing.assert_allclose(patient @ right, [1, 0, 0], atol=1e-12)  # patient's left right
    assert first_view(volume) == anterior_view(volume.patient_axes)


def test_a_ct_is_first_shown_with_the_ct_presets_facing_the_patient():
    volume = ct_volume(np.eye(3).tolist())
    settings = first_settings(volume)
    assert settings.tf1d == transfer_function(built_in(FIRST_CT), volume)
    assert settings.tf2d == transfer_function_2d(built_in(FIRST_CT_2D), volume)
    assert settings.shading == CT_SHADING and settings.mode == RenderMode.COMPOSITE
    assert settings.camera.rotation == anterior_view(volume.patient_axes)
    assert first_settings(ct_volume(None)).camera.rotation == SCAN_VIEW, "no axes: scan view"


def test_other_data_is_first_shown_with_the_automatic_tf():
    volume = potted(True)
    settings = first_settings(volume, mode=RenderMode.MIP)
    assert settings.tf1d == auto_tf1d(volume) != RenderSettings.for_volume(volume).tf1d
    assert settings.camera.rotation == SCAN_VIEW_UPRIGHT and settings.mode == RenderMode.MIP
    assert settings.tf2d == RenderSettings.for_volume(volume).tf2d


def test_the_default_2d_widget_shows_a_bright_surface():
    from volvis.render import render

    volume = potted(False)
    settings = RenderSettings.for_volume(
        volume, mode=RenderMode.TF2D, image=ImageSettings(width=32, height=32)
    )
    assert render(volume, settings).image.max() > 0.8


@pytest.mark.data
def test_the_bonsai_stands_upright_and_the_pig_stays_on_its_plate():
    folder = shared_folder(DATA, "the real scans")
    assert first_view(read_volume(folder / "bonsai_scivis" / "bonsai.nhdr")) == SCAN_VIEW_UPRIGHT
    assert first_view(read_volume(folder / "pig8.fld")) == SCAN_VIEW
