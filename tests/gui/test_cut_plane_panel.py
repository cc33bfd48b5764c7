"""The cutting plane in the app: making a clipping plane the cut, choosing the front half's
technique and opacity, and dragging, flipping and removing the cut like any plane."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("PySide6")

from PySide6.QtCore import QPoint, Qt
from tests.gui.test_clip_planes_panel import (
    CENTRE,
    OBLIQUE,
    ctrl_drag,
    make_volume,
    shown_texts,
    side_midpoints,
)
from tests.gui.test_crop_box_panel import plain_view, still_document

from volvis.analysis.presets import transfer_function
from volvis.gui.clip_planes import all_planes, as_clipping_plane, as_cut, with_plane, without_plane
from volvis.gui.main_window import technique_text
from volvis.gui.panels.clip_planes import HIDDEN_TEXT, OWN_TF_TEXT, SAME_TF_TEXT
from volvis.io.presets import presets_for
from volvis.model import Camera, RenderMode, RenderSettings
from volvis.model.settings import CapStyle, Clip, ClipPlane, CutPlane, FrontHalf
from volvis.render.registry import MODES

Z_PLANE = ClipPlane(point_xyz=CENTRE, normal_xyz=(0.0, 0.0, 1.0))


@pytest.fixture
def still_doc():
    return still_document(make_volume())


def test_the_cut_is_numbered_after_the_clipping_planes_and_edited_in_its_place():
    cut = CutPlane(point_xyz=CENTRE, normal_xyz=(1.0, 0.0, 0.0), front=FrontHalf(opacity=0.5))
    clip = Clip(planes=(OBLIQUE, Z_PLANE), cut=cut)
    assert all_planes(clip) == (OBLIQUE, Z_PLANE, cut)
    turned = ClipPlane(point_xyz=(1.0, 2.0, 3.0), normal_xyz=(0.0, 1.0, 0.0))
    edited = with_plane(clip, 2, turned)
    assert edited.planes == clip.planes and edited.cut.front == cut.front
    assert edited.cut.point_xyz == turned.point_xyz and edited.cut.normal_xyz == (0.0, 1.0, 0.0)
    assert with_plane(clip, 0, turned).planes == (turned, Z_PLANE)
    assert without_plane(clip, 2) == Clip(planes=(OBLIQUE, Z_PLANE))
    assert without_plane(clip, 0) == Clip(planes=(Z_PLANE,), cut=cut)
    swapped = as_cut(clip, 0)  # the cut before becomes a clipping plane
    assert swapped.cut.point_xyz == OBLIQUE.point_xyz and swapped.cut.front == FrontHalf()
    assert swapped.planes == (Z_PLANE, ClipPlane(point_xyz=CENTRE, normal_xyz=(1.0, 0.0, 0.0)))
    assert as_clipping_plane(Clip(cut=cut)) == Clip(
        planes=(ClipPlane(**cut.model_dump(exclude={"front"})),)
    )


def test_front_back_makes_the_selected_plane_the_cut_and_back_in_one_undo_step_each(
    planes, still_doc
):
    assert not planes.cut_button.isEnabled() and not planes.front_box.isEnabled()
    planes.add_actions["z"].trigger()
    planes.add_actions["x"].trigger()
    planes.list.setCurrentRow(0)
    assert planes.cut_button.isEnabled() and not planes.cut_button.isChecked()
    assert not planes.front_box.isEnabled()
    planes.cut_button.click()
    clip = still_doc.settings.clip
    assert clip.cut == CutPlane(point_xyz=CENTRE, normal_xyz=(0.0, 0.0, 1.0))
    assert [plane.normal_xyz for plane in clip.planes] == [(1.0, 0.0, 0.0)]
    assert planes.selected == 1 and planes.cut_button.isChecked()
    assert shown_texts(planes)[1] == "Cut: z (front +z), through (11.75, -1, 2.5) mm"
    assert planes.front_box.isEnabled() and planes.front_box.currentText() == HIDDEN_TEXT
    assert planes.front_opacity.value() == 100.0
    planes.cut_button.click()
    assert still_doc.settings.clip.cut is None and len(still_doc.settings.clip.planes) == 2
    assert still_doc.undo() and still_doc.settings.clip.cut is not None
    assert planes.cut_button.isChecked()
    assert still_doc.undo() and still_doc.settings.clip.cut is None


def test_the_front_half_s_technique_and_opacity_are_set_on_the_cut(planes, still_doc):
    planes.add_actions["y"].trigger()
    planes.cut_button.click()
    planes.front_box.setCurrentIndex(planes.front_box.findData(RenderMode.MIP.value))
    planes.front_opacity.setValue(40.0)
    front = still_doc.settings.clip.cut.front
    assert front == FrontHalf(mode=RenderMode.MIP, opacity=0.4)
    assert planes.front_box.currentText() == MODES[RenderMode.MIP].label
    planes.front_box.setCurrentIndex(planes.front_box.findData(""))
    assert still_doc.settings.clip.cut.front.mode is None
    assert still_doc.undo() and still_doc.settings.clip.cut.front.mode is RenderMode.MIP


def test_flip_and_remove_act_on_the_cut_and_it_keeps_its_front(planes, still_doc):
    front = FrontHalf(mode=RenderMode.COMPOSITE, opacity=0.3)
    cut = CutPlane(point_xyz=CENTRE, normal_xyz=(0.0, 1.0, 0.0), front=front)
    still_doc.update(clip=Clip(planes=(Z_PLANE,), cut=cut))
    planes.list.setCurrentRow(1)
    assert planes.front_box.currentText() == MODES[RenderMode.COMPOSITE].label
    assert planes.front_opacity.value() == 30.0
    planes.flip_button.click()
    assert still_doc.settings.clip.cut == cut.model_copy(update={"normal_xyz": (-0.0, -1.0, -0.0)})
    planes.remove_button.click()
    assert still_doc.settings.clip == Clip(planes=(Z_PLANE,))


def test_a_ctrl_drag_moves_the_selected_cut_and_keeps_its_front(qtbot, still_doc):
    view = plain_view(qtbot, still_doc)
    front = FrontHalf(mode=RenderMode.ISOSURFACE)
    cut = CutPlane(point_xyz=CENTRE, normal_xyz=(2.0, 0.0, 0.0), front=front)
    still_doc.update(camera=Camera(), clip=Clip(planes=(OBLIQUE,), cut=cut))
    view.select_plane(1)
    centre = view.image_rect().center().toPoint()  # the scan view: +x to the right
    ctrl_drag(qtbot, view, centre, [centre + QPoint(20, 0), centre + QPoint(40, 0)])
    moved = still_doc.settings.clip.cut
    assert still_doc.settings.clip.planes == (OBLIQUE,) and moved.front == front
    assert moved.point_xyz[0] > CENTRE[0] and moved.point_xyz[1:] == CENTRE[1:]
    assert np.allclose(moved.normal_xyz, cut.normal_xyz)
    assert still_doc.undo() and still_doc.settings.clip.cut == cut


def test_the_cut_faces_box_sets_the_cap_style_in_one_undo_step(planes, still_doc):
    assert not planes.cap_box.isEnabled() and planes.cap_box.currentText() == "Open"
    planes.add_actions["z"].trigger()
    assert planes.cap_box.isEnabled()
    planes.cap_box.setCurrentIndex(planes.cap_box.findData(CapStyle.TF.value))
    assert still_doc.settings.clip.cap is CapStyle.TF
    assert still_doc.settings.clip.planes == (Z_PLANE,)
    assert still_doc.undo() and still_doc.settings.clip.cap is CapStyle.NONE
    assert planes.cap_box.currentText() == "Open"


def test_the_status_bar_names_the_front_half_s_technique():
    settings = RenderSettings(mode=RenderMode.ISOSURFACE)
    assert technique_text(settings) == "Isosurface"
    front = FrontHalf(mode=RenderMode.COMPOSITE, opacity=0.35)
    cut = CutPlane(point_xyz=CENTRE, normal_xyz=(0.0, 0.0, 1.0), front=front)
    with_cut = settings.model_copy(update={"clip": Clip(cut=cut)})
    assert technique_text(with_cut) == (
        "Isosurface · front: Compositing (1-D transfer function) at 35%"
    )
    hidden = settings.model_copy(
        update={"clip": Clip(cut=cut.model_copy(update={"front": FrontHalf()}))}
    )
    assert technique_text(hidden) == "Isosurface · front hidden"


def test_a_click_on_a_plane_s_outline_selects_it(qtbot, still_doc):
    view = plain_view(qtbot, still_doc)
    cut = CutPlane(point_xyz=CENTRE, normal_xyz=(0.0, 1.0, 0.0))
    camera = Camera.from_angles(30.0, 25.0)
    still_doc.update(camera=camera, clip=Clip(planes=(OBLIQUE,), cut=cut))
    clicked = []
    view.plane_clicked.connect(clicked.append)
    for number in (1, 0):
        x, y = side_midpoints(view, still_doc, number)[0]
        qtbot.mouseClick(view, Qt.MouseButton.LeftButton, pos=QPoint(x, y))
        assert view.selected_plane == number
    assert clicked == [1, 0] and still_doc.settings.camera == camera
    corner = view.image_rect().topLeft().toPoint() + QPoint(2, 2)
    qtbot.mouseClick(view, Qt.MouseButton.LeftButton, pos=corner)
    assert clicked == [1, 0] and view.selected_plane == 0


def test_the_front_half_takes_a_preset_s_transfer_function_or_the_renderer_s(planes, still_doc):
    planes.add_actions["z"].trigger()
    planes.cut_button.click()
    box = planes.front_tf_box
    assert box.isEnabled() and box.placeholderText() == SAME_TF_TEXT
    box.showPopup()
    box.hidePopup()
    names = [box.itemText(index) for index in range(box.count())]
    assert names[0] == SAME_TF_TEXT and len(names) > 1
    preset = next(p for p in presets_for(still_doc.volume) if p.name == names[1])
    before = still_doc.settings.tf1d
    box.activated.emit(1)
    front = still_doc.settings.clip.cut.front
    assert front.tf1d == transfer_function(preset, still_doc.volume)
    assert still_doc.settings.tf1d == before, "the back half keeps the renderer's"
    assert box.placeholderText() == OWN_TF_TEXT
    box.activated.emit(0)
    assert still_doc.settings.clip.cut.front.tf1d is None
    assert still_doc.undo() and still_doc.settings.clip.cut.front.tf1d is not None
