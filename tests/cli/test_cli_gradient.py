"""The commands compute the gradient volume first (with progress) exactly when the render mode's
registry entry says a frame reads it."""

from __future__ import annotations

import dataclasses

import pytest

from volvis.cli import progress
from volvis.data import nested_shells
from volvis.model import RenderMode, RenderSettings, Shading
from volvis.render import MODES
from volvis.render.registry import GradientUse


@pytest.fixture
def computed(monkeypatch) -> list:
    calls: list = []
    monkeypatch.setattr(progress, "ensure_gradient", calls.append)
    return calls


@pytest.mark.parametrize("mode", list(RenderMode))
@pytest.mark.parametrize("shaded", [False, True])
def test_the_gradient_is_computed_first_when_the_entry_says_the_frame_reads_it(
    computed, mode, shaded
):
    volume = nested_shells(24)
    settings = RenderSettings(mode=mode, shading=Shading(enabled=shaded))
    progress.ensure_gradient_for(volume, settings)
    assert computed == ([volume] if MODES[mode].reads_gradient(settings) else [])


def test_the_commands_read_the_trait_from_the_entry(computed, monkeypatch):
    entry = MODES[RenderMode.MIP]
    monkeypatch.setitem(
        MODES, RenderMode.MIP, dataclasses.replace(entry, gradient=GradientUse.ALWAYS)
    )
    volume = nested_shells(24)
    progress.ensure_gradient_for(volume, RenderSettings(mode=RenderMode.MIP))
    assert computed == [volume]
