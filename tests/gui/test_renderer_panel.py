"""The renderer panel follows the render modes' registry: labels and which fields apply."""

from __future__ import annotations

import dataclasses

import pytest

pytest.importorskip("PySide6")

from volvis.gui.panels.renderer import SECTION_GROUPS, RendererPanel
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
