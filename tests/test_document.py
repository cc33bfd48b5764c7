"""The document: section signals, undo/redo with coalesced gestures, the modified flag."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from volvis.document import SECTIONS, Document, first_settings
from volvis.model import Camera, RenderMode, RenderSettings, Shading, Volume
from volvis.model.scene import VolumeReference


class Clock:
    """A clock the test moves by hand."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def volume() -> Volume:
    data = np.arange(4 * 5 * 6, dtype=np.uint8).reshape(4, 5, 6)
    return Volume(data, name="tiny")


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def doc(volume: Volume, clock: Clock) -> Document:
    document = Document(clock=clock)
    document.open(volume, VolumeReference(path="tiny.raw", sha256=volume.sha256))
    return document


def record(signal) -> list:
    calls: list = []
    signal.connect(lambda *args: calls.append(args))
    return calls


def test_every_settings_section_has_its_signal(doc: Document):
    assert set(SECTIONS) == set(RenderSettings.model_fields)
    for name in SECTIONS:
        assert doc.section_signal(name) is getattr(doc, f"{name}_changed")
    with pytest.raises(KeyError, match="camera"):
        doc.section_signal("kamera")


def test_open_uses_the_volume_defaults_and_is_unmodified(doc: Document, volume: Volume):
    assert doc.settings == first_settings(volume)
    assert doc.scene.volume.path == "tiny.raw"
    assert not doc.modified and not doc.can_undo and not doc.can_redo


def test_an_edit_emits_only_the_changed_section(doc: Document):
    cameras, shadings, changes = (
        record(doc.camera_changed),
        record(doc.shading_changed),
        record(doc.settings_changed),
    )
    camera = Camera(zoom=2.0)
    assert doc.update(camera=camera)
    assert cameras == [(camera,)]
    assert shadings == []
    assert changes == [(doc.settings, False)]
    assert doc.settings.camera == camera


def test_an_edit_that_changes_nothing_is_not_recorded(doc: Document):
    changes = record(doc.settings_changed)
    assert not doc.update(camera=doc.settings.camera)
    assert changes == [] and not doc.can_undo and not doc.modified


def test_values_are_validated_and_coerced(doc: Document):
    doc.update(mode="mip")
    assert doc.settings.mode is RenderMode.MIP
    with pytest.raises(ValidationError):
        doc.update(mode="no-such-mode")
    with pytest.raises(KeyError, match="unknown settings section"):
        doc.update(colour=(1, 1, 1))
    assert doc.settings.mode is RenderMode.MIP


def test_undo_and_redo_walk_the_snapshots(doc: Document):
    start = doc.settings
    shaded = start.shading.enabled
    doc.update(mode="mip")
    doc.update(shading=Shading(enabled=not shaded))
    after = doc.settings
    modes = record(doc.mode_changed)
    assert doc.undo()
    assert doc.settings.mode is RenderMode.MIP and doc.settings.shading.enabled == shaded
    assert doc.undo()
    assert doc.settings == start
    assert modes == [(start.mode,)]
    assert not doc.undo()
    assert doc.redo() and doc.redo()
    assert doc.settings == after
    assert not doc.redo()


def test_a_new_edit_clears_the_redo_list(doc: Document):
    doc.update(mode="mip")
    doc.undo()
    doc.update(mode="slicer")
    assert not doc.can_redo
    doc.undo()
    assert doc.settings.mode is RenderMode.COMPOSITE


def test_a_history_step_knows_the_sections_it_changes(doc: Document):
    assert doc.undo_sections == () and doc.redo_sections == ()
    doc.update(mode="mip")
    doc.update(camera=Camera(zoom=2.0), shading=Shading(enabled=not doc.settings.shading.enabled))
    assert doc.undo_sections == ("camera", "shading")
    doc.undo()
    assert doc.undo_sections == ("mode",) and doc.redo_sections == ("camera", "shading")
    doc.undo()
    assert doc.undo_sections == () and doc.redo_sections == ("mode",)


def test_a_drag_is_one_undo_step_and_continuous(doc: Document, clock: Clock):
    start = doc.settings
    changes = record(doc.settings_changed)
    for zoom in (1.5, 2.0, 2.5):
        clock.now += 0.05
        doc.update(camera=Camera(zoom=zoom), coalesce="camera")
    doc.end_gesture()
    assert [continuous for _, continuous in changes] == [True, True, True]
    doc.update(camera=Camera(zoom=3.0), coalesce="camera")
    doc.undo()
    assert doc.settings.camera.zoom == 2.5
    doc.undo()
    assert doc.settings == start


def test_edits_of_other_kinds_or_after_a_pause_start_new_steps(doc: Document, clock: Clock):
    initial = doc.settings.shading.enabled
    doc.update(camera=Camera(zoom=2.0), coalesce="camera")
    doc.update(shading=Shading(enabled=not initial), coalesce="shading.enabled")
    clock.now += 0.1
    doc.update(camera=Camera(zoom=3.0), coalesce="camera")
    clock.now += 10.0
    doc.update(camera=Camera(zoom=4.0), coalesce="camera")
    undone = []
    while doc.undo():
        undone.append((doc.settings.camera.zoom, doc.settings.shading.enabled))
    flipped = not initial
    assert undone == [(3.0, flipped), (2.0, flipped), (2.0, initial), (1.0, initial)]


def test_modified_follows_the_saved_snapshot(doc: Document, tmp_path):
    flags = record(doc.modified_changed)
    doc.update(mode="mip")
    assert doc.modified
    doc.undo()
    assert not doc.modified
    doc.redo()
    doc.mark_saved(tmp_path / "a.json")
    assert not doc.modified and doc.scene_path == str(tmp_path / "a.json")
    doc.undo()
    assert doc.modified
    assert flags == [(True,), (False,), (True,), (False,), (True,)]


def test_opening_another_volume_resets_history_and_announces_every_section(doc: Document):
    doc.update(mode="mip")
    other = Volume(np.zeros((3, 3, 3), np.uint8), name="zeros")
    volumes, sections = record(doc.volume_changed), record(doc.tf1d_changed)
    doc.open(other, VolumeReference(demo=True, sha256=other.sha256), RenderSettings(mode="slicer"))
    assert volumes == [(other,)] and len(sections) == 1
    assert doc.volume is other and doc.settings.mode is RenderMode.SLICER
    assert not doc.can_undo and not doc.modified and doc.scene_path is None


def test_the_image_size_follows_the_view_in_every_snapshot_without_an_undo_step(doc: Document):
    doc.update(mode="mip")
    doc.update(mode="average")
    doc.undo()
    changes = record(doc.image_changed)
    assert doc.resize_image(300, 200)
    assert not doc.resize_image(300, 200), "the same size changes nothing"
    assert len(changes) == 1 and doc.settings.mode is RenderMode.MIP
    assert doc.undo_sections == ("mode",) and doc.redo_sections == ("mode",)
    doc.undo()
    assert (doc.settings.image.width, doc.settings.image.height) == (300, 200)
    assert not doc.modified, "back at the opened settings, whatever the window's size"
    doc.redo()
    doc.redo()
    assert doc.settings.mode is RenderMode.AVERAGE and doc.settings.image.width == 300
    with pytest.raises(ValidationError):
        doc.resize_image(0, 200)
