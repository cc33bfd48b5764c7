"""A volume whose voxel type has no compiled gradient passes yet opens at once: its statistics
and first settings come from the passes in NumPy (the same values) while another process
compiles them for the next volume of that type."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("PySide6")

from volvis.document import first_settings
from volvis.gui import loading
from volvis.gui.stats import compute_stats
from volvis.gui.tasks import Task
from volvis.io.sources import open_source
from volvis.model import gradient


def _fresh_demo():
    return open_source(demo=True)


def _refuse(*_args):
    raise AssertionError("a compiled pass ran before it was cached")


def test_a_first_volume_of_its_type_loads_with_the_passes_in_numpy(monkeypatch):
    volume = _fresh_demo().volume
    expected_stats, expected_settings = compute_stats(volume), first_settings(volume)
    started = []
    monkeypatch.setattr(loading, "loading_cached", lambda _dtype: False)
    monkeypatch.setattr(loading, "start_loading_compile", started.append)
    for name in ("_gradient_slab", "_largest_magnitudes", "_strided_magnitudes"):
        monkeypatch.setattr(gradient, name, _refuse)
    messages = []
    loaded = loading.load_demo(Task(1, lambda _serial, _fraction, text: messages.append(text)))
    assert started and all(dtype == np.uint8 for dtype in started)
    assert not any("Compiling" in text for text in messages), "nobody waits for a compile"
    assert loaded.settings == expected_settings
    np.testing.assert_array_equal(loaded.stats.joint.counts, expected_stats.joint.counts)
    np.testing.assert_array_equal(loaded.stats.counts, expected_stats.counts)
    assert loaded.stats.gradient_max == expected_stats.gradient_max
    np.testing.assert_array_equal(loaded.volume.gradient(), volume.gradient())


def test_cached_passes_run_compiled(monkeypatch):
    monkeypatch.setattr(loading, "loading_cached", lambda _dtype: True)
    monkeypatch.setattr(loading, "start_loading_compile", _refuse)
    in_numpy = []
    compute = loading.compute_stats
    monkeypatch.setattr(
        loading,
        "compute_stats",
        lambda volume, progress: (
            in_numpy.append(gradient._IN_NUMPY.get()) or compute(volume, progress)
        ),
    )
    loading.load_demo(Task(1, lambda *_args: None))
    assert in_numpy == [False]
