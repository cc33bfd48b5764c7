"""The renderer panel follows the render modes' registry: labels and which fields apply."""

from __future__ import annotations

import dataclasses

import pytest

pytest.importorskip("PySide6")

from volvis.gui.panels.renderer import OFFSET_STEPS_PER_VOXEL, SECTION_GROUPS, RendererPanel
from volvis.gui.widgets import SECTION_NAMES
from volvis.model import RenderMode
from volvis.render import MODES


@pytest.fixture
def panel(qtbot, doc):
    widget = RendererPanel(doc)
    qtbot.addWidget(widget)
    return widget


def test_the_mode_box_lists_every_registered_mode_by_its_label(panel):
    items = [
        (panel.mode_box.itemText(i), panel.mode_box.itemData(i))
        for i in range(panel.mode_box.count())
    ]
    assert items == [(entry.label, mode.value) for mode, entry in MODES.items()]


@pytest.mark.parametrize("mode", list(RenderMode))
def test_a_group_applies_exactly_in_the_modes_whose_entry_reads_its_section(panel, doc, mode):
    doc.update(mode=mode)
    sections = MODES[mode].sections
    for section in SECTION_GROUPS:
        assert panel.groups[section].isEnabled() == (section in sections), section
    assert panel.step_field.isEnabled() == ("sampling" in sections)


def test_the_panel_reads_the_traits_from_the_entry(qtbot, doc, monkeypatch):
    entry = MODES[RenderMode.MIP]
    monkeypatch.setitem(
        MODES, RenderMode.MIP, dataclasses.replace(entry, sections=entry.sections | {"shading"})
    )
    panel = RendererPanel(doc)
    qtbot.addWidget(panel)
    doc.update(mode=RenderMode.MIP)
    assert panel.groups["shading"].isEnabled()
    assert "Maximum intensity" in panel.groups["shading"].toolTip()


def test_the_groups_are_titled_by_the_section_names(panel):
    for section in SECTION_GROUPS:
        assert panel.groups[section].title() == SECTION_NAMES[section]


def test_the_offset_slider_range_changes_only_with_the_depth_along_the_view(
    panel, doc, small_volume, monkeypatch
):
    slider = panel.offset_slider
    ranges: list[tuple[int, int]] = []
    set_range = slider.setRange
    monkeypatch.setattr(
        slider, "setRange", lambda low, high: (ranges.append((low, high)), set_range(low, high))
    )
    camera = doc.settings.camera
    doc.update(camera=camera.model_copy(update={"zoom": 2.0}))
    doc.update(camera=camera.model_copy(update={"pan": (3.0, 1.0)}))
    assert ranges == [], "the view direction, and so the depth, did not change"
    turned = camera.rotated((0.0, 1.0, 0.0), 30.0)
    doc.update(camera=turned)
    step = min(small_volume.spacing) / OFFSET_STEPS_PER_VOXEL
    depth = small_volume.depth_along(turned.basis()[2])
    assert len(ranges) == 1 and slider.maximum() * step == pytest.approx(depth / 2, abs=step)


def test_the_pre_integration_box_sets_the_option_and_is_only_for_the_1d_tf(panel, doc):
    assert not panel.pre_integration_box.isChecked() and panel.pre_integration_box.isEnabled()
    panel.pre_integration_box.click()
    assert doc.settings.sampling.pre_integrated
    doc.update(mode=RenderMode.TF2D)
    assert not panel.pre_integration_box.isEnabled()
    doc.update(mode=RenderMode.COMPOSITE)
    assert panel.pre_integration_box.isEnabled()
    doc.undo()
    doc.undo()
    doc.undo()
    assert not doc.settings.sampling.pre_integrated and not panel.pre_integration_box.isChecked()


def test_the_jitter_box_turns_jittered_ray_starts_on_and_off_as_one_undo_step(panel, doc):
    assert not panel.jitter_box.isChecked() and not doc.settings.sampling.jitter
    panel.jitter_box.click()
    assert doc.settings.sampling.jitter
    doc.undo()
    assert not doc.settings.sampling.jitter and not panel.jitter_box.isChecked()
    doc.update(sampling=doc.settings.sampling.model_copy(update={"jitter": True}))
    assert panel.jitter_box.isChecked()
