"""Front and back techniques: a cutting plane splits the volume into two halves drawn differently.

About this technique (the VolVis assignment's cutting plane; docs/rendering.md, "Front and
back"): the cutting plane ``clip.cut`` splits what the crop box and the clipping planes keep
into the *front* half, on the side its normal points to, and the *back* half. Each half is cast
as its own frame, clipped by the cutting plane as by one more clipping plane, with its own
technique and transfer function: the back half with the settings' own, the front half with
``cut.front``'s (hidden when its mode is null). Every ray crosses the plane at most once, so it
meets one half wholly before the other: the half on the eye's side (perspective), or the half
the view direction leaves (orthographic). Each half's frame is kept as premultiplied colour and
opacity (``cast_row``'s RGBA images), and the near half is laid over the far one and both over
the background with the over operator (``kernels.layers``), the front half's opacity scaled by
``cut.front.opacity``: ``C = C_near + (1 − A_near)·(C_far + (1 − A_far)·background)``.
"""

from __future__ import annotations

from volvis.model.settings import Clip, ClipPlane, CutPlane, RenderSettings
from volvis.model.volume import Volume
from volvis.render.derived import kernel_data
from volvis.render.rays import from_normal_side, ray_parameters


def halves(settings: RenderSettings) -> tuple[RenderSettings | None, RenderSettings]:
    """The settings of the front half (None: hidden) and of the back half of a frame with a
    cutting plane: each the settings' own, clipped to its half, without a cutting plane."""
    cut = settings.clip.cut
    assert cut is not None, "halves are only defined with a cutting plane"
    back = _clipped(settings, cut, cut.normal_xyz)
    front = cut.front
    if front.mode is None:
        return None, back
    sides = {
        name: getattr(front, name)
        for name in ("tf1d", "tf2d", "isosurface")
        if getattr(front, name) is not None
    }
    sides["mode"] = front.mode
    inverse = tuple(-component for component in cut.normal_xyz)
    return _clipped(settings, cut, inverse).model_copy(update=sides), back


def frame_parts(settings: RenderSettings) -> tuple[RenderSettings, ...]:
    """The settings of each frame cast for ``settings``: itself, or both halves of its cut."""
    if settings.clip.cut is None:
        return (settings,)
    return tuple(half for half in halves(settings) if half is not None)


def _clipped(settings: RenderSettings, cut: CutPlane, normal_xyz) -> RenderSettings:
    """``settings`` keeping the side of the cut that ``normal_xyz`` points away from."""
    plane = ClipPlane(point_xyz=cut.point_xyz, normal_xyz=normal_xyz)
    clip = Clip(box=settings.clip.box, planes=(*settings.clip.planes, plane), cap=settings.clip.cap)
    return settings.model_copy(update={"clip": clip})


def front_first(volume: Volume, settings: RenderSettings) -> bool:
    """Whether the rays of a frame of ``settings`` meet the front half of its cutting plane
    before the back half."""
    rays = ray_parameters(volume, kernel_data(volume).shape, settings.camera, 1, 1)
    return from_normal_side(volume, rays, settings.clip.cut)
