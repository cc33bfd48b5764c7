"""The status bar's words for a frame (``main_window.frame_text``)."""

from __future__ import annotations

import numpy as np

from volvis.gui.main_window import frame_text
from volvis.model import ImageSettings, RenderSettings, Volume
from volvis.render.frame_queue import FrameRequest


def test_the_status_says_what_a_frame_shows_its_level_of_detail_and_size():
    volume = Volume(np.zeros((34, 128, 64), dtype=np.uint8))
    settings = RenderSettings(image=ImageSettings(width=851, height=774))
    request = FrameRequest(1, volume, settings, True, "1/8 res, step 4")
    assert frame_text(request) == "1/8 res, step 4 · 851×774"
    assert frame_text(request, 1) == "1/8 res, step 4 · level 1: 32×64×17 voxels · 851×774"
