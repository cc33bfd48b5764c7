"""Frames read in bricks from an OME-Zarr pyramid (``volvis.render.bricked``): at level 0 they
equal the frame of the volume held whole, in every technique and view, across many parts and
the volume's edges; only the parts a view covers are read; the cache keeps to its budget."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from tests.render.helpers import BEHIND, PERSPECTIVE, TURNED, blob_volume, settings_for
from tests.render.reference import reference_render

from volvis.io import read_volume
from volvis.io.omezarr_write import write_omezarr
from volvis.model import Camera, IsoSurface, Projection, RenderMode, Sampling, Shading
from volvis.model.memory import MEMORY_BUDGET_BYTES
from volvis.model.settings import Clip, ClipPlane, CutPlane, FrontHalf
from volvis.model.transfer import TransferFunction2D, TriangleWidget
from volvis.render import bricked, pyramid_view, render
from volvis.render.bricked import PartCache, part_cache, part_layout
from volvis.render.pyramid_view import frame_pyramid_level
from volvis.render.registry import MODES

ONE_LEVEL = 1.0 / 255.0
SIZE = (40, 32)
SHAPE_ZYX = (30, 34, 38)
#: Bricks of 8 voxels; a budget that makes parts of a few bricks (dozens of parts).
CHUNK = 8
SMALL_BUDGET = 24_000


def _store(tmp_path, volume, name="blob.ome.zarr"):
    return write_omezarr(volume, tmp_path / name, chunk=CHUNK)


def bricked_volume(path, level=0, budget=SMALL_BUDGET):
    """The store at ``path`` opened with the coarsest level in memory and frames reading
    ``level`` in bricks under ``budget`` bytes."""
    token = MEMORY_BUDGET_BYTES.set(1)
    try:
        volume = read_volume(path, level=level)
    finally:
        MEMORY_BUDGET_BYTES.reset(token)
    assert volume.pyramid_level == len(volume.pyramid.levels) - 1
    pyramid = dataclasses.replace(volume.pyramid, budget_bytes=budget)
    return dataclasses.replace(volume, pyramid=pyramid)


@pytest.fixture(scope="module")
def whole():
    return blob_volume("uint8", shape_zyx=SHAPE_ZYX)


@pytest.fixture(scope="module")
def stored(whole, tmp_path_factory):
    return _store(tmp_path_factory.mktemp("bricks"), whole)


def _settings(volume, mode: RenderMode, camera: Camera = TURNED, **fields):
    if mode is RenderMode.TF2D:
        widget = TriangleWidget(intensity=150.0, radius=45.0, g_max=60.0, color=(1.0, 0.6, 0.3),
                                opacity=0.35)  # fmt: skip
        fields.setdefault("tf2d", TransferFunction2D(widgets=(widget,)))
    if mode is RenderMode.ISOSURFACE:
        fields.setdefault("isosurface", IsoSurface(value=120.0))
    return settings_for(volume, size=SIZE, mode=mode, camera=camera, **fields)


def _agree(whole, volume, settings) -> float:
    result = render(volume, settings)
    assert result.bricks is not None and result.bricks.level == 0
    return float(np.abs(result.image - render(whole, settings).image).max())


MERGED = [mode for mode in RenderMode if MODES[mode].merge is not None]


@pytest.mark.parametrize("mode", MERGED)
@pytest.mark.parametrize("camera", [TURNED, BEHIND, PERSPECTIVE], ids=["turned", "behind", "persp"])
def test_every_technique_at_level_0_equals_the_volume_held_whole(whole, stored, mode, camera):
    volume = bricked_volume(stored)
    settings = _settings(whole, mode, camera, shading=Shading(enabled=True))
    result = render(volume, settings)
    assert result.bricks.parts_cast > 10  # rays cross many parts' faces
    assert _agree(whole, volume, settings) <= ONE_LEVEL


def test_minimum_intensity_of_dense_matter(tmp_path):
    whole = blob_volume("uint8", shape_zyx=SHAPE_ZYX, inverted=True)
    volume = bricked_volume(_store(tmp_path, whole))
    assert _agree(whole, volume, _settings(whole, RenderMode.MINIP)) <= ONE_LEVEL


@pytest.mark.parametrize("octant", range(8))
def test_views_from_every_octant(whole, stored, octant):
    camera = Camera.from_angles(
        azimuth_deg=45.0 + 90.0 * (octant % 4), elevation_deg=30.0 if octant < 4 else -30.0,
        zoom=1.6,
        projection=Projection.PERSPECTIVE if octant % 2 else Projection.ORTHOGRAPHIC,
    )  # fmt: skip
    settings = _settings(whole, RenderMode.COMPOSITE, camera, shading=Shading(enabled=True))
    assert _agree(whole, bricked_volume(stored), settings) <= ONE_LEVEL


def test_the_eye_inside_the_volume_sees_every_part(whole, stored):
    camera = PERSPECTIVE.model_copy(update={"fov_deg": 160.0})
    for mode in (RenderMode.COMPOSITE, RenderMode.MIP):
        assert _agree(whole, bricked_volume(stored), _settings(whole, mode, camera)) <= ONE_LEVEL


@pytest.mark.parametrize("termination", [0.5, 0.95, 1.0])
@pytest.mark.parametrize("step", [0.5, 1.0, 2.0])
def test_steps_and_early_termination(whole, stored, termination, step):
    sampling = Sampling(step_voxels=step, early_termination=termination)
    settings = _settings(whole, RenderMode.COMPOSITE, BEHIND, sampling=sampling)
    assert _agree(whole, bricked_volume(stored), settings) <= ONE_LEVEL


def test_jitter_and_pre_integration(whole, stored):
    for sampling in (
        Sampling(pre_integrated=True, step_voxels=2.0),
        Sampling(jitter=True, step_voxels=1.5),
    ):
        settings = _settings(whole, RenderMode.COMPOSITE, TURNED, sampling=sampling)
        assert _agree(whole, bricked_volume(stored), settings) <= ONE_LEVEL


def test_crop_box_clipping_plane_and_cut(whole, stored):
    plane = ClipPlane(point_xyz=(19.0, 17.0, 14.0), normal_xyz=(0.3, -0.5, 0.8))
    cut = CutPlane(point_xyz=(17.0, 16.0, 15.0), normal_xyz=(0.0, 0.6, 0.8),
                   front=FrontHalf(mode=RenderMode.MIP, opacity=0.6))  # fmt: skip
    clips = [Clip(box=((4.0, 3.0, 2.0), (30.0, 28.0, 25.0)), planes=(plane,)), Clip(cut=cut)]
    volume = bricked_volume(stored)
    for clip in clips:
        held = volume.pyramid.levels[volume.pyramid_level]
        if clip.box is not None:  # the crop box is in the index space of the level in memory
            scale = np.asarray(volume.pyramid.levels[0].spacing) / np.asarray(held.spacing)
            shift = (np.asarray(volume.pyramid.levels[0].origin) - np.asarray(held.origin)) / (
                np.asarray(held.spacing)
            )
            box = tuple(tuple(np.asarray(corner) * scale + shift) for corner in clip.box)
            settings = _settings(whole, RenderMode.COMPOSITE, clip=clip)
            mine = settings.model_copy(update={"clip": clip.model_copy(update={"box": box})})
            difference = np.abs(render(volume, mine).image - render(whole, settings).image)
            assert difference.max() <= ONE_LEVEL
        else:
            assert _agree(whole, volume, _settings(whole, RenderMode.COMPOSITE, clip=clip)) <= (
                ONE_LEVEL
            )


def test_anisotropic_int16_at_the_volume_s_edges(tmp_path):
    """Odd sizes: the last bricks and parts are cut short by the volume's faces."""
    whole = blob_volume("int16", spacing=(0.7, 1.0, 1.9), shape_zyx=(21, 37, 29))
    volume = bricked_volume(_store(tmp_path, whole))
    for mode in (RenderMode.COMPOSITE, RenderMode.AVERAGE, RenderMode.ISOSURFACE):
        fields = {"isosurface": IsoSurface(value=800.0)} if mode is RenderMode.ISOSURFACE else {}
        settings = _settings(whole, mode, BEHIND, shading=Shading(enabled=True), **fields)
        assert _agree(whole, volume, settings) <= ONE_LEVEL


def test_the_reference_renderer_agrees_on_a_multi_brick_volume(tmp_path):
    whole = blob_volume("uint8", shape_zyx=(18, 20, 22))
    volume = bricked_volume(_store(tmp_path, whole), budget=8_000)
    for mode in (RenderMode.COMPOSITE, RenderMode.MIP, RenderMode.AVERAGE):
        settings = _settings(whole, mode, TURNED, sampling=Sampling(early_termination=1.0))
        result = render(volume, settings)
        assert result.bricks.parts_cast > 4
        assert np.abs(result.image - reference_render(whole, settings)).max() <= ONE_LEVEL


def test_hidden_parts_are_not_read(whole, stored):
    """Behind an opaque front every pixel is done: those parts are skipped unread."""
    volume = bricked_volume(stored, budget=2_500)  # parts of one brick
    settings = _settings(whole, RenderMode.ISOSURFACE, TURNED, isosurface=IsoSurface(value=20.0))
    result = render(volume, settings)
    assert result.bricks.parts_skipped > 0
    assert _agree(whole, volume, settings) <= ONE_LEVEL


def test_a_zoomed_view_reads_only_the_parts_it_covers(whole, stored, monkeypatch):
    monkeypatch.setattr(bricked, "MAX_PART_VOXELS", 1000)  # small parts, all held in the cache
    volume = bricked_volume(stored, budget=10**9)
    camera = Camera.from_angles(azimuth_deg=0.0, elevation_deg=0.0, zoom=6.0, pan=(8.0, 6.0))
    settings = _settings(whole, RenderMode.MIP, camera)
    layout = part_layout(volume.pyramid, 0, bricked.ghost_voxels(settings), 1 + 1)
    rays = pyramid_view.level_rays(volume, settings, 0)
    shape = (settings.image.height, settings.image.width)
    seen = [
        p
        for p in layout.parts
        if pyramid_view.covered(rays, (p.lower_xyz, p.upper_xyz), SHAPE_ZYX, shape) is not None
    ]
    result = render(volume, settings)
    assert result.bricks.bytes_read == sum(
        pyramid_view.box_voxels(p.start_zyx, p.stop_zyx) for p in seen
    )  # uint8
    assert result.bricks.parts_cast == len(seen) < len(layout.parts) / 2
    assert _agree(whole, volume, settings) <= ONE_LEVEL
    again = render(volume, settings)  # cached: nothing read again
    assert again.bricks.bytes_read == 0


def test_the_cache_keeps_to_its_budget(whole, stored):
    volume = bricked_volume(stored, budget=40_000)
    cache = part_cache(volume.pyramid)
    for camera in (TURNED, BEHIND, PERSPECTIVE):
        for shading in (False, True):
            settings = _settings(whole, RenderMode.COMPOSITE, camera,
                                 shading=Shading(enabled=shading))  # fmt: skip
            render(volume, settings)
            assert 0 < cache.held_bytes <= cache.budget_bytes


def test_the_cache_drops_what_the_frame_has_not_used_least_recently_first():
    cache = PartCache(budget_bytes=3 * (1000 + 1000))
    made = []

    def frame(keys):
        cache.begin_frame()
        for key in keys:
            cache.get((key,), 1000, 1, lambda key=key: load(key))
            assert cache.held_bytes <= cache.budget_bytes

    def load(key):
        made.append(key)
        return blob_volume("uint8", shape_zyx=(10, 10, 10))  # 1000 voxels

    frame("abc")
    frame("ad")  # b is the least recently used of those this frame has not used
    assert made == [*"abcd"]
    frame("bcd")  # b drops c, the least recently used; c drops a
    assert made == [*"abcdbc"]
    assert cache.bytes_read == 6 * 1000


def test_a_frame_larger_than_the_cache_reads_again_only_what_does_not_fit():
    cache = PartCache(budget_bytes=3 * (1000 + 1000))
    made = []
    for _frame in range(3):
        cache.begin_frame()
        for key in "abcde":
            cache.get((key,), 1000, 1, lambda key=key: made.append(key) or
                      blob_volume("uint8", shape_zyx=(10, 10, 10)))  # fmt: skip
    assert made == [*"abcde", *"cde", *"cde"]  # a and b stay; the last used goes


def test_parts_fit_a_share_of_the_budget(stored):
    volume = bricked_volume(stored)
    layout = part_layout(volume.pyramid, 0, ghost=4, bytes_per_voxel=2)
    voxels = volume.pyramid.levels[0].voxels
    assert len(layout.parts) >= np.ceil(voxels * 2 / (SMALL_BUDGET * pyramid_view.PART_SHARE))
    for part in layout.parts:  # parts are cut on bricks
        assert all(v % CHUNK == 0 or np.isinf(v) for v in (*part.lower_xyz, *part.upper_xyz))


def test_the_level_follows_the_size_of_a_voxel_on_screen(whole, stored):
    volume = bricked_volume(stored)
    policy = dataclasses.replace(volume.pyramid, level_policy=None)
    auto = dataclasses.replace(volume, pyramid=policy)
    diagonal = policy.levels[0].diagonal
    cases = [(diagonal, 1.0, 0), (diagonal / 2, 1.0, 1), (diagonal / 4, 1.0, 2),
             (diagonal / 4, 4.0, 0), (diagonal / 4, 2.0, 1), (8, 1.0, 2)]  # fmt: skip
    for pixels, zoom, level in cases:
        size = max(8, int(pixels))
        settings = settings_for(whole, (size, size), camera=Camera(zoom=zoom))
        expected = min(level, len(policy.levels) - 1)
        assert frame_pyramid_level(auto, settings) == expected, (pixels, zoom)
    settings = settings_for(whole, (8, 8))
    assert frame_pyramid_level(volume, settings) == 0  # the policy names level 0


def test_a_coarser_level_looks_as_thick(whole, stored):
    """The opacities are for the finest level's voxels at every level: level 1 is blurrier,
    not denser."""
    settings = _settings(whole, RenderMode.COMPOSITE, TURNED)
    fine = render(bricked_volume(stored, level=0), settings).image
    coarse = render(bricked_volume(stored, level=1), settings)
    assert coarse.bricks.level == 1
    assert abs(float(coarse.image.mean()) - float(fine.mean())) < 0.02


def test_frames_at_the_level_in_memory_are_not_read_in_bricks(stored, whole):
    volume = bricked_volume(stored, level=len(read_volume(stored).pyramid.levels) - 1)
    result = render(volume, _settings(whole, RenderMode.COMPOSITE))
    assert result.bricks is None
    drag = render(bricked_volume(stored), _settings(whole, RenderMode.COMPOSITE), interactive=True)
    assert drag.bricks is None  # drag frames read the level in memory
