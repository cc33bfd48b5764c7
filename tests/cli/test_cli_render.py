"""``volvis render`` / ``rerender``: PNGs carry their scene and the build that rendered them, and
render again bit for bit on the same build (a difference says how large it is)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from tests.analysis.test_first_picture import potted
from tests.cli.conftest import PHANTOM, SIZE, blob

from volvis.interaction.views import SCAN_VIEW_UPRIGHT
from volvis.io.png import read_png, read_png_scene, write_png
from volvis.model import Camera
from volvis.model.scene import Scene
from volvis.render.build import current_build


def test_render_writes_a_png_with_its_scene_and_rerender_gives_the_same_pixels(
    volvis, npy_volume, tmp_path
):
    first, second = tmp_path / "first.png", tmp_path / "second.png"
    result = volvis(
        "render", npy_volume, "--mode", "composite", "--size", SIZE, "--azimuth", "30", "-o", first
    )
    assert result.code == 0, result.err
    scene = read_png_scene(first)
    assert scene.volume.path == str(npy_volume)
    assert len(scene.volume.sha256) == 64
    assert (scene.settings.image.width, scene.settings.image.height) == (48, 40)
    assert scene.build == current_build()

    result = volvis("rerender", first, "-o", second)
    assert result.code == 0, result.err
    assert f"identical to {first}: bit for bit (same build and CPU)" in result.out
    assert result.out.count("\n") == 1
    pixels_first, _ = read_png(first)
    pixels_second, _ = read_png(second)
    assert pixels_first.shape == (40, 48, 4)
    assert pixels_first[..., :3].max() > 0, "the blob should be visible"
    np.testing.assert_array_equal(pixels_first, pixels_second)
    assert read_png_scene(second) == scene


def test_the_demo_and_phantoms_are_referenced_by_name(volvis, tmp_path):
    out = tmp_path / "p.png"
    assert volvis("render", *PHANTOM, "--mode", "mip", "--size", SIZE, "-o", out).code == 0
    reference = read_png_scene(out).volume
    assert (reference.phantom, reference.path, reference.demo) == ("nested_shells", None, False)
    assert reference.options["n"] == 24
    result = volvis("rerender", out, "-o", tmp_path / "again.png")
    assert result.code == 0 and "bit for bit" in result.out


@pytest.mark.parametrize(
    ("assignment", "check"),
    [
        ("mode=mip", lambda s: s.mode == "mip"),
        ("camera.zoom=2.5", lambda s: s.camera.zoom == 2.5),
        ("image.background=[0,0,0.2]", lambda s: s.image.background == (0.0, 0.0, 0.2)),
        ("sampling.step_voxels=0.5", lambda s: s.sampling.step_voxels == 0.5),
        ("window.high=180", lambda s: s.window.high == 180.0),
        (
            'tf1d.points=[{"value":10,"a":0},{"value":250,"r":0.5,"a":0.7}]',
            lambda s: (
                [(p.value, p.r, p.a) for p in s.tf1d.points] == [(10, 1.0, 0.0), (250, 0.5, 0.7)]
            ),
        ),
        ("tf2d.widgets.0.opacity=0.9", lambda s: s.tf2d.widgets[0].opacity == 0.9),
        ("shading.enabled=true", lambda s: s.shading.enabled),
        ("slicer.use_tf=true", lambda s: s.slicer.use_tf),
        ("isosurface.value=150", lambda s: s.isosurface.value == 150.0),
    ],
)
def test_set_reaches_every_settings_section(volvis, npy_volume, tmp_path, assignment, check):
    out = tmp_path / "set.png"
    result = volvis("render", npy_volume, "--size", SIZE, "--set", assignment, "-o", out)
    assert result.code == 0, result.err
    assert check(read_png_scene(out).settings)


def test_set_applies_after_the_shortcuts(volvis, npy_volume, tmp_path):
    out = tmp_path / "order.png"
    result = volvis(
        "render",
        npy_volume,
        "--size",
        SIZE,
        "--zoom",
        "3",
        "--set",
        "camera.zoom=1.5",
        "--elevation",
        "20",
        "-o",
        out,
    )
    assert result.code == 0, result.err
    camera = read_png_scene(out).settings.camera
    assert camera.zoom == 1.5
    np.testing.assert_allclose(camera.rotation, Camera.from_angles(0.0, 20.0).rotation, atol=1e-12)


@pytest.mark.parametrize(
    ("assignment", "named"),
    [
        ("camera.zom=2", "unknown setting 'camera.zom' (camera has rotation, zoom"),
        ("colour=1", "unknown setting 'colour'"),
        ("tf2d.widgets.5.opacity=1", "tf2d.widgets has indices 0..0"),
        ("camera.zoom=-1", "camera.zoom: Input should be greater than or equal to 0.001 (got -1)"),
        ("mode=volume", "mode: Input should be 'slicer'"),
        ("shading.enabled=maybe", "shading.enabled: Input should be a valid boolean"),
        ("image.background=[0,0,2]", "image.background.2: Input should be less than or equal to 1"),
    ],
)
def test_a_wrong_key_or_value_exits_2_naming_it(volvis, npy_volume, tmp_path, assignment, named):
    out = tmp_path / "never.png"
    result = volvis("render", npy_volume, "--size", SIZE, "--set", assignment, "-o", out)
    assert result.code == 2
    assert result.err.startswith("volvis: error: ") and named in result.err
    assert result.err.count("\n") == 1 and "Traceback" not in result.err
    assert not out.exists()


def test_rerender_refuses_a_changed_volume_unless_forced(volvis, npy_volume, tmp_path):
    image = tmp_path / "before.png"
    assert volvis("render", npy_volume, "--size", SIZE, "--mode", "mip", "-o", image).code == 0
    needed = read_png_scene(image).volume.sha256
    np.save(npy_volume, blob()[::-1].copy())

    result = volvis("rerender", image, "-o", tmp_path / "after.png")
    assert result.code == 2
    assert str(npy_volume) in result.err and needed in result.err and "--force" in result.err
    assert not (tmp_path / "after.png").exists()

    result = volvis("rerender", image, "-o", tmp_path / "after.png", "--force")
    assert result.code == 0
    assert result.err.startswith("volvis: warning: ") and needed in result.err
    rendered = read_png_scene(tmp_path / "after.png").volume.sha256
    assert rendered != needed, "the new image's scene names the volume it was made from"


def test_rerender_says_which_file_and_digest_it_needs(volvis, npy_volume, tmp_path):
    image = tmp_path / "img.png"
    assert volvis("render", npy_volume, "--size", SIZE, "--mode", "mip", "-o", image).code == 0
    needed = read_png_scene(image).volume.sha256
    npy_volume.unlink()
    result = volvis("rerender", image, "-o", tmp_path / "again.png")
    assert result.code == 2
    assert f"needs the volume {npy_volume} (sha256 {needed})" in result.err


def test_rerender_finds_a_relative_volume_beside_the_image(volvis, tmp_path, monkeypatch):
    folder = tmp_path / "project"
    folder.mkdir()
    np.save(folder / "vol.npy", blob())
    monkeypatch.chdir(folder)
    assert volvis("render", "vol.npy", "--size", SIZE, "--mode", "mip", "-o", "img.png").code == 0
    monkeypatch.chdir(tmp_path)
    result = volvis("rerender", "project/img.png", "-o", "again.png")
    assert result.code == 0, result.err
    assert "bit for bit" in result.out


def _altered(image, levels: int, pixels: list[tuple[int, int, int]]) -> None:
    """Rewrite ``image`` with the given ``(row, col, channel)`` values moved by ``levels``, its
    scene kept."""
    original, _ = read_png(image)
    altered = original.astype(np.int16)
    for row, col, channel in pixels:
        value = altered[row, col, channel]
        altered[row, col, channel] = value + levels if value + levels <= 255 else value - levels
    write_png(image, altered.astype(np.uint8), read_png_scene(image))


WITHIN = "largest difference 1/255 in 2 pixels, within 1/255 (same build and CPU)"
BEYOND = "largest difference 3/255 in 1 pixel, beyond the 1/255 that builds and CPUs may differ by"


@pytest.mark.parametrize(
    ("levels", "pixels", "code", "says"),
    [(1, [(5, 7, 0), (20, 30, 2), (20, 30, 1)], 0, WITHIN), (3, [(12, 40, 1)], 1, BEYOND)],
)
def test_rerender_reports_how_far_altered_pixels_differ(
    volvis, npy_volume, tmp_path, levels, pixels, code, says
):
    image = tmp_path / "img.png"
    assert volvis("render", npy_volume, "--size", SIZE, "--mode", "mip", "-o", image).code == 0
    _altered(image, levels, pixels)
    result = volvis("rerender", image, "-o", tmp_path / "again.png")
    assert result.code == code, result.err
    assert f"differs from {image}: {says}" in result.out
    assert read_png(tmp_path / "again.png")[0].shape == (40, 48, 4), "written either way"


def test_rerender_cannot_compare_an_image_of_another_size(volvis, npy_volume, tmp_path):
    image = tmp_path / "img.png"
    assert volvis("render", npy_volume, "--size", SIZE, "--mode", "mip", "-o", image).code == 0
    pixels, _ = read_png(image)
    write_png(image, pixels[:, :47].copy(), read_png_scene(image))
    result = volvis("rerender", image, "-o", tmp_path / "again.png")
    assert result.code == 1
    assert f"cannot compare with {image}: it is 47×40 pixels, the scene 48×40" in result.out


def test_rerender_names_what_differs_in_the_build(volvis, npy_volume, tmp_path):
    image = tmp_path / "img.png"
    assert volvis("render", npy_volume, "--size", SIZE, "--mode", "mip", "-o", image).code == 0
    pixels, _ = read_png(image)
    scene = read_png_scene(image)
    other = scene.build.model_copy(update={"cpu": "generic", "numba": "0.1"})
    write_png(image, pixels, scene.model_copy(update={"build": other}))
    result = volvis("rerender", image, "-o", tmp_path / "again.png")
    assert result.code == 0
    assert (
        f"(another build or CPU: numba 0.1 → {scene.build.numba}, "
        f"cpu generic → {scene.build.cpu})" in result.out
    )
    write_png(image, pixels, scene.model_copy(update={"build": None}))
    result = volvis("rerender", image, "-o", tmp_path / "again.png")
    assert result.code == 0 and "does not record its build" in result.out


def test_render_from_a_scene_file_alone_uses_its_volume(volvis, npy_volume, tmp_path):
    scene_file = tmp_path / "s.json"
    assert (
        volvis("defaults", npy_volume, "--mode", "slicer", "--size", SIZE, "-o", scene_file).code
        == 0
    )
    out = tmp_path / "from-scene.png"
    result = volvis("render", "--scene", scene_file, "--set", "camera.zoom=2", "-o", out)
    assert result.code == 0, result.err
    scene = read_png_scene(out)
    saved = Scene.from_json(scene_file.read_text())
    assert scene.volume == saved.volume
    assert scene.settings == saved.settings.model_copy(
        update={"camera": saved.settings.camera.model_copy(update={"zoom": 2.0})}
    )


def test_render_needs_a_volume_and_a_png_name(volvis, tmp_path):
    result = volvis("render", "-o", tmp_path / "x.png")
    assert result.code == 2 and "give a volume" in result.err
    result = volvis("render", "--demo", "-o", tmp_path / "x.jpg")
    assert result.code == 2 and "must end in .png" in result.err


def test_ctrl_c_during_a_render_leaves_no_file(volvis, npy_volume, tmp_path, monkeypatch):
    import volvis.render as engine

    original = engine.render

    def interrupt(fraction):
        raise KeyboardInterrupt

    def interrupted_render(volume, settings, **options):
        return original(volume, settings, **(options | {"progress": interrupt}))

    monkeypatch.setattr(engine, "render", interrupted_render)
    out = tmp_path / "out" / "img.png"
    out.parent.mkdir()
    result = volvis("render", npy_volume, "--size", SIZE, "--mode", "mip", "-o", out)
    assert result.code == 130
    assert list(out.parent.iterdir()) == []


def test_scene_of_a_png_prints_the_embedded_scene(volvis, npy_volume, tmp_path):
    image = tmp_path / "img.png"
    assert volvis("render", npy_volume, "--size", SIZE, "--mode", "mip", "-o", image).code == 0
    result = volvis("scene", image)
    assert result.code == 0
    assert Scene.from_json(result.out) == read_png_scene(image)
    assert json.loads(result.out)["settings"]["mode"] == "mip"


def test_a_volume_opens_upright_and_the_angles_turn_that_view(volvis, tmp_path):
    path = tmp_path / "plant.npy"
    np.save(path, np.asarray(potted(base_at_first_row=True).data))
    plain, turned = tmp_path / "plain.png", tmp_path / "turned.png"
    assert volvis("render", path, "--size", SIZE, "-o", plain).code == 0
    assert read_png_scene(plain).settings.camera.rotation == SCAN_VIEW_UPRIGHT
    assert volvis("render", path, "--elevation", "20", "--size", SIZE, "-o", turned).code == 0
    expected = Camera.from_angles(0.0, 20.0, start=SCAN_VIEW_UPRIGHT).rotation
    np.testing.assert_allclose(read_png_scene(turned).settings.camera.rotation, expected)
