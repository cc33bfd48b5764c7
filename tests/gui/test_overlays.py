"""Reading the picture: the orientation marker, the legend and the value probe."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("PySide6")

from PySide6.QtCore import QEvent, QPoint, QPointF
from PySide6.QtWidgets import QApplication

from volvis.gui.main_window import MainWindow
from volvis.gui.overlays import Overlay, legend_for
from volvis.gui.probe import NOTHING_TEXT, ProbeReader
from volvis.gui.render_view import RenderView
from volvis.model import (
    ControlPoint,
    IsoSurface,
    RenderMode,
    RenderSettings,
    TransferFunction1D,
    TransferFunction2D,
    TriangleWidget,
    Volume,
)
from volvis.model.settings import ImageSettings
from volvis.render.probe import probe


@pytest.fixture
def view(qtbot, doc):
    widget = RenderView(doc)
    widget.resize(320, 240)
    qtbot.addWidget(widget)
    widget.show()
    qtbot.waitExposed(widget)
    frame = np.full((40, 48, 4), 255, np.uint8)
    frame[..., :3] = (40, 90, 160)
    widget.show_frame(frame)
    return widget


def corner_pixels(widget: RenderView) -> tuple[np.ndarray, np.ndarray]:
    """The bottom left and top right 80×60 corners of the drawn frame, as RGB arrays."""
    image = widget.grab().toImage()
    rect = widget.image_rect()

    def block(columns: range, rows: range) -> np.ndarray:
        return np.array([[image.pixelColor(x, y).getRgb()[:3] for x in columns] for y in rows])

    left, top = int(rect.left()) + 1, int(rect.top()) + 1
    right, bottom = int(rect.right()) - 1, int(rect.bottom()) - 1
    return (
        block(range(left, left + 80), range(bottom - 60, bottom)),
        block(range(right - 80, right), range(top, top + 60)),
    )


def test_the_marker_and_the_legend_cover_their_corners_and_can_be_hidden(view):
    plain = (40, 90, 160)
    marker, legend = corner_pixels(view)
    assert (marker != plain).any(axis=-1).mean() > 0.2, "the marker is drawn bottom left"
    assert (legend != plain).any(axis=-1).mean() > 0.4, "the legend is drawn top right"
    view.set_overlay(Overlay.ORIENTATION, False)
    marker, legend = corner_pixels(view)
    assert (marker == plain).all() and (legend != plain).any()
    view.set_overlay(Overlay.LEGEND, False)
    assert not view.overlay_shown(Overlay.LEGEND)
    assert all((corner == plain).all() for corner in corner_pixels(view))


def test_the_legend_follows_the_technique(small_volume):
    tf = TransferFunction1D(
        points=(ControlPoint(value=0.0, r=1.0, a=0.0), ControlPoint(value=300.0, b=0.5, a=0.8))
    )
    settings = RenderSettings.for_volume(small_volume, tf1d=tf)
    legend = legend_for(small_volume, settings)
    assert legend.title == "Transfer function" and legend.opacity
    assert (legend.low, legend.high) == (0.0, 300.0)  # widened to the last control point
    np.testing.assert_allclose(legend.rgba[[0, -1]], [[1, 1, 1, 0], [1, 1, 0.5, 0.8]])
    grey = legend_for(small_volume, settings.model_copy(update={"mode": RenderMode.MIP}))
    assert grey.title == "Grey window" and not grey.opacity
    assert (grey.low, grey.high) == settings.window.resolve(small_volume.value_range)
    np.testing.assert_allclose(grey.rgba[-1], [1, 1, 1, 1])


def test_the_2d_and_iso_legends_show_what_each_value_can_look_like(small_volume):
    widget = TriangleWidget(intensity=100.0, radius=20.0, opacity=0.6, color=(1, 0, 0), g_max=9)
    settings = RenderSettings.for_volume(
        small_volume,
        mode=RenderMode.TF2D,
        tf2d=TransferFunction2D(widgets=(widget,)),
        isosurface=IsoSurface(value=125.0, color=(0.0, 1.0, 0.0)),
    )
    legend = legend_for(small_volume, settings)
    values = np.linspace(legend.low, legend.high, len(legend.rgba))
    peak = int(np.argmax(legend.rgba[:, 3]))
    assert values[peak] == pytest.approx(100.0, abs=1.0)
    assert legend.rgba[peak, 3] == pytest.approx(0.6, abs=0.02)
    assert (legend.rgba[np.abs(values - 100.0) > 20.0, 3] == 0).all()
    iso = legend_for(small_volume, settings.model_copy(update={"mode": RenderMode.ISOSURFACE}))
    assert iso.title == "Isosurface at 125"
    values = np.linspace(iso.low, iso.high, len(iso.rgba))
    np.testing.assert_array_equal(iso.rgba[:, 3], values >= 125.0)


def test_values_in_hounsfield_units_say_so():
    data = np.linspace(-1000, 2000, 8**3).reshape(8, 8, 8).astype(np.int16)
    volume = Volume(data, metadata={"modality": "CT"})
    legend = legend_for(volume, RenderSettings.for_volume(volume))
    assert legend.title == "Transfer function (HU)"


def test_hovering_gives_the_pixel_under_the_pointer_and_leaving_clears_it(qtbot, view, doc):
    pixels = []
    view.hovered.connect(pixels.append)
    rect = view.image_rect()
    qtbot.mouseMove(view, QPoint(int(rect.left() + 0.25 * rect.width()), int(rect.center().y())))
    assert pixels[-1] == (20, 12)  # 48×40 pixels: a quarter across, half way down
    assert view.pixel_at(QPointF(rect.left() - 2.0, rect.top())) is None
    QApplication.sendEvent(view, QEvent(QEvent.Type.Leave))
    assert pixels[-1] is None


def test_the_probe_reads_the_latest_pixel_at_most_once_per_interval(qtbot, view, doc):
    doc.volume.gradient()  # as the app's loading does: the probe then gives |∇f| too
    reader = ProbeReader(doc, view)
    readings = []
    reader.probed.connect(lambda result, text: readings.append((result, text)))
    view.hovered.emit((20, 24))
    view.hovered.emit((20, 23))
    view.hovered.emit((20, 22))
    assert len(readings) == 1, "the later positions wait for the interval"
    qtbot.waitUntil(lambda: len(readings) == 2, timeout=2000)
    centre, text = readings[0]
    assert centre.what == "first visible"
    assert text.startswith("First visible sample: ") and "units" in text and "|∇f|" in text
    view.hovered.emit((0, 0))
    qtbot.waitUntil(lambda: len(readings) == 3, timeout=2000)
    assert readings[-1] == (None, NOTHING_TEXT)  # the corner ray sees nothing
    view.hovered.emit(None)
    assert readings[-1] == (None, "")


@pytest.fixture
def window(shown_window):
    """The shown main window (``conftest.shown_window``)."""
    return shown_window


def test_the_probe_shows_in_the_status_bar_and_on_both_histograms(qtbot, window, doc):
    doc.update(image=ImageSettings(width=48, height=40), mode=RenderMode.MIP)
    window.view.hovered.emit((20, 24))
    expected = probe(doc.volume, doc.settings, 20, 24)
    assert window.probe_label.text().startswith("Maximum: ")
    assert window.tf1d_editor.canvas._probe == expected.value
    assert window.tf2d_editor.canvas._probe == (expected.value, expected.gradient_magnitude)
    window.view.hovered.emit(None)
    assert window.probe_label.text() == ""
    assert window.tf1d_editor.canvas._probe is None and window.tf2d_editor.canvas._probe is None


def test_the_overlay_toggles_are_in_the_view_menu_and_remembered(qtbot, window, preferences, doc):
    action = window.overlay_actions[Overlay.LEGEND]
    assert action.isChecked() and window.view.overlay_shown(Overlay.LEGEND)
    action.trigger()
    assert not window.view.overlay_shown(Overlay.LEGEND)
    again = MainWindow(preferences, doc)
    qtbot.addWidget(again)
    assert not again.overlay_actions[Overlay.LEGEND].isChecked()
    assert not again.view.overlay_shown(Overlay.LEGEND)
    assert again.view.overlay_shown(Overlay.ORIENTATION)
