"""Capping: where a clipping plane cuts the volume open, the cut face shows the slice through it.

About this technique (docs/rendering.md, "Caps"): what the crop box and the clipping planes keep
is convex, so a ray enters it through at most one face. Where that face is a clipping plane's,
the ray's first point lies on the plane, in front of all its samples: the cap there is the
plane's slice, drawn as the slicer draws its plane (one trilinear sample where the ray meets the
plane, only inside the box and on the kept side of every plane), grey through the value window
(``clip.cap = "grey"``, opaque) or coloured by the 1-D transfer function (``"tf"``, with its
opacity), and laid over the frame with the over operator. A plane is entered only by rays that
cross it from the side it cuts away, which all the rays of a frame do or none do
(``rays.from_normal_side``); so a frame draws the caps of those planes only, one slicer pass
each (one sample a ray). With a cutting plane, each half's frame caps its own planes, the
cutting plane among them.
"""

from __future__ import annotations

import numpy as np

from volvis.model.settings import CapStyle, ClipPlane, RenderSettings
from volvis.model.volume import Volume
from volvis.render.rays import from_normal_side
from volvis.render.registry import MODES


def capped_planes(
    volume: Volume, settings: RenderSettings, rays: np.ndarray
) -> tuple[ClipPlane, ...]:
    """The clipping planes whose caps a frame of ``settings`` with ``rays`` (``RAYS``) draws:
    none unless ``clip.cap`` asks for them and the technique takes them, else the planes its
    rays enter through."""
    if settings.clip.cap is CapStyle.NONE or not MODES[settings.mode].capped:
        return ()
    return tuple(plane for plane in settings.clip.planes if from_normal_side(volume, rays, plane))
