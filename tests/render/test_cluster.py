"""Frames cast on a real Dask ``LocalCluster`` of worker processes equal the local frame;
lost workers and unreachable schedulers fail cleanly."""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest
from tests.render.helpers import BEHIND, PERSPECTIVE, TURNED, blob_volume, settings_for

from volvis.model import ImageSettings, IsoSurface, RenderMode, Sampling, Shading
from volvis.model.settings import CapStyle, Clip, ClipPlane, ClusterError, CutPlane, FrontHalf
from volvis.render import distributed as dist
from volvis.render import render

pytest.importorskip("distributed")

ONE_LEVEL = 1.0 / 255.0
LAYOUT = dist.Layout(parts=6, brick_voxels=8)


@pytest.fixture(scope="module")
def client():
    client = dist.connect(None, 2)
    yield client
    cluster = client.cluster
    client.close()
    cluster.close()


@pytest.fixture(scope="module")
def volume():
    return blob_volume("uint8", shape_zyx=(26, 30, 34))


def _settings(volume, mode, camera=TURNED, **fields):
    if mode is RenderMode.ISOSURFACE:
        fields.setdefault("isosurface", IsoSurface(value=120.0))
    return settings_for(volume, size=(36, 28), mode=mode, camera=camera, **fields)


@pytest.mark.parametrize(
    "mode",
    [RenderMode.COMPOSITE, RenderMode.MIP, RenderMode.AVERAGE, RenderMode.ISOSURFACE],
)
def test_cluster_frame_equals_the_local_frame(client, volume, mode):
    for camera in (TURNED, PERSPECTIVE):
        settings = _settings(volume, mode, camera, shading=Shading(enabled=True))
        result = dist.render_on_cluster(client, volume, settings, layout=LAYOUT)
        assert np.abs(result.image - render(volume, settings).image).max() <= ONE_LEVEL
        assert result.samples > 0
    frame = result.cluster
    assert frame.workers == 2 and frame.bytes_received > 0 and frame.cluster_s > 0.0


def test_render_takes_the_client_and_keeps_parts_on_their_workers(client, volume):
    settings = _settings(volume, RenderMode.COMPOSITE, BEHIND)
    first = render(volume, settings, cluster=client)
    placed = next(iter(dist._placements[volume].values()))
    again = render(volume, settings, cluster=client)
    assert next(iter(dist._placements[volume].values())) is placed  # not sent again
    assert np.array_equal(first.image, again.image)
    assert np.abs(first.image - render(volume, settings).image).max() <= ONE_LEVEL


def test_cut_caps_and_slicer_on_the_cluster(client, volume):
    plane = ClipPlane(point_xyz=(17.0, 15.0, 13.0), normal_xyz=(0.4, 0.2, 0.9))
    cut = CutPlane(
        point_xyz=plane.point_xyz, normal_xyz=plane.normal_xyz,
        front=FrontHalf(mode=RenderMode.MIP),
    )  # fmt: skip
    clips = [Clip(planes=(plane,), cap=CapStyle.GREY), Clip(cut=cut)]
    for clip in clips:
        settings = _settings(volume, RenderMode.COMPOSITE, clip=clip)
        local = render(volume, settings).image
        assert np.abs(dist.render_on_cluster(client, volume, settings, layout=LAYOUT).image
                      - local).max() <= ONE_LEVEL  # fmt: skip
    slicer = _settings(volume, RenderMode.SLICER)
    assert np.array_equal(
        render(volume, slicer, cluster=client).image, render(volume, slicer).image
    )


def test_a_worker_killed_mid_frame(client, volume):
    """Killing a worker process while it casts: the frame completes (its part sent again to
    the workers left) or fails with one ClusterError; the next frame is right."""
    big = blob_volume("uint8", shape_zyx=(60, 64, 70))
    settings = settings_for(
        big, size=(320, 240), mode=RenderMode.COMPOSITE, camera=TURNED,
        sampling=Sampling(step_voxels=0.1, early_termination=1.0),
    )  # fmt: skip
    small = settings.model_copy(update={"image": ImageSettings(width=16, height=12)})
    dist.render_on_cluster(client, big, small)  # the parts are on the workers
    outcome: dict[str, object] = {}

    def frame() -> None:
        try:
            outcome["image"] = dist.render_on_cluster(client, big, settings).image
        except ClusterError as error:
            outcome["error"] = error

    thread = threading.Thread(target=frame)
    thread.start()
    time.sleep(0.3)
    pids = client.run(os.getpid)
    os.kill(pids[sorted(pids)[0]], signal.SIGKILL)
    thread.join(timeout=240)
    assert not thread.is_alive()
    local = render(big, settings).image
    if "image" in outcome:
        assert np.abs(outcome["image"] - local).max() <= ONE_LEVEL
    else:
        assert "Dask cluster" in str(outcome["error"])
    client.wait_for_workers(2, timeout=60)
    after = dist.render_on_cluster(client, big, settings)
    assert np.abs(after.image - local).max() <= ONE_LEVEL


def test_unreachable_scheduler_fails_fast():
    start = time.perf_counter()
    with pytest.raises(ClusterError, match="cannot reach the Dask scheduler"):
        dist.connect("tcp://127.0.0.1:9", None, timeout_s=2.0)
    assert time.perf_counter() - start < 15.0


@pytest.mark.parametrize("whole", [True, False])
def test_movie_frames_in_parallel_or_sort_last(client, volume, monkeypatch, whole):
    """A movie's frames come whole from the workers in parallel where the volume fits one,
    else sort-last one after the other; in order, and the local frames either way."""
    from volvis.interaction.camera_paths import turntable

    if not whole:
        monkeypatch.setattr(dist, "WHOLE_FRAME_SHARE", 0.0)
    first = _settings(volume, RenderMode.COMPOSITE, shading=Shading(enabled=True))
    movie = turntable(first, "y", 5)
    assert dist.fits_a_worker(client, volume, first) is whole
    results = list(dist.frames(client, volume, movie))
    assert [result.settings for result in results] == list(movie)
    for result in results:
        assert result.cluster.whole is whole
        expected = render(volume, result.settings).image
        assert np.abs(result.image - expected).max() <= ONE_LEVEL


# --- a pyramid's parts, read by the workers from the store ---------------------------------


def _store_volume(tmp_path, whole, level):
    """``whole`` written as an OME-Zarr store and opened with its coarsest level in memory,
    frames reading ``level``."""
    from volvis.io import read_volume
    from volvis.io.omezarr_write import write_omezarr
    from volvis.model.memory import MEMORY_BUDGET_BYTES

    path = write_omezarr(whole, tmp_path / "blob.ome.zarr", chunk=8)
    token = MEMORY_BUDGET_BYTES.set(1)
    try:
        return read_volume(path, level=level)
    finally:
        MEMORY_BUDGET_BYTES.reset(token)


def test_workers_read_their_parts_from_the_store(client, volume, tmp_path):
    stored = _store_volume(tmp_path, volume, level=0)
    assert stored.pyramid_level > 0
    for mode in (RenderMode.COMPOSITE, RenderMode.MIP):
        settings = _settings(volume, mode, BEHIND, shading=Shading(enabled=True))
        result = dist.render_on_cluster(client, stored, settings, layout=LAYOUT)
        assert np.abs(result.image - render(volume, settings).image).max() <= ONE_LEVEL
        assert result.cluster.workers == 2
    placement = next(iter(dist._placements[stored].values()))
    assert len(placement.parts) == LAYOUT.parts
    read = dict(placement.volumes)
    where = client.who_has(list(read.values()))
    for index, future in read.items():  # each read where it is cast
        assert list(where[future.key]) == [placement.workers[index]]
    dist.render_on_cluster(client, stored, settings, layout=LAYOUT)
    assert all(placement.volumes[index] is future for index, future in read.items())


def test_workers_read_only_the_parts_the_view_covers(client, volume, tmp_path):
    from volvis.model import Camera

    stored = _store_volume(tmp_path, volume, level=0)
    camera = Camera.from_angles(azimuth_deg=0.0, elevation_deg=0.0, zoom=5.0, pan=(8.0, 6.0))
    settings = _settings(volume, RenderMode.MIP, camera)
    result = dist.render_on_cluster(client, stored, settings, layout=dist.Layout(12, 8))
    assert np.abs(result.image - render(volume, settings).image).max() <= ONE_LEVEL
    placement = next(iter(dist._placements[stored].values()))
    assert 0 < len(placement.volumes) < len(placement.parts)
