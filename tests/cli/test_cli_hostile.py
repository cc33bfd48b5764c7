"""Hostile input and awkward outputs on the command line (issue 13): one ``volvis: error:`` line
and exit status 2 each, warnings one line each, nothing left behind when a movie is stopped."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, PngImagePlugin
from tests.cli.conftest import SIZE, blob
from tests.io.conftest import write_dicom_series, write_nifti

import volvis.render as engine
from volvis.cli import info as info_command
from volvis.io import read_volume
from volvis.io.png import SCENE_KEY, read_png, read_png_scene, write_png
from volvis.model.scene import MAX_SCENE_JSON_BYTES, Scene, VolumeReference


def _one_error(result, *words: str) -> str:
    """Assert ``result`` is exit status 2 with one short ``volvis: error:`` line naming
    ``words``; returns the line."""
    assert result.code == 2, result
    assert result.err.startswith("volvis: error: ") and result.err.count("\n") == 1, result.err
    assert "Traceback" not in result.err and len(result.err) < 400, result.err
    for word in words:
        assert word in result.err
    return result.err


@pytest.fixture
def no_rendering(monkeypatch):
    """Make any render fail the test: errors must come before the work."""

    def rendered(*_args, **_kwargs):
        raise AssertionError("rendered before the error was found")

    monkeypatch.setattr(engine, "render", rendered)


def _scene_text(zoom: str) -> str:
    return (
        '{"schema_version": 2, "volume": {"demo": true, "sha256": "' + "0" * 64 + '"}, '
        '"settings": {"camera": {"zoom": ' + zoom + "}}}"
    )


# --- deep nesting and huge numbers ----------------------------------------------------------

DEEP = "[" * 100_000


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["render", "--demo", "--set", f"camera.zoom={DEEP}", "-o", "{tmp}/x.png"], "--set"),
        (["defaults", "--phantom", "sphere", "--phantom-param", f"n={DEEP}"], "--phantom-param n"),
        (["scene", "{tmp}/deep.json"], "deep.json"),
    ],
)
def test_deeply_nested_json_is_one_line(volvis, tmp_path, no_rendering, argv, named):
    (tmp_path / "deep.json").write_text(DEEP)
    _one_error(volvis(*(a.replace("{tmp}", str(tmp_path)) for a in argv)), named)


HUGE_INT = str(10**400)


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["--set", "camera.zoom=1e999"], "--set camera.zoom"),
        (["--set", f"camera.zoom={HUGE_INT}"], "--set camera.zoom"),
        (["--set", "camera.zoom=NaN"], "--set camera.zoom"),
        (["--set", f"image.width={'9' * 5000}"], "--set image.width"),
        (["--azimuth", "1e999"], "--azimuth"),
        (["--zoom", "inf"], "--zoom"),
        (["--size", f"{HUGE_INT}x3"], "image.width"),
        (["--scene", "{tmp}/inf.json"], "inf.json"),
        (["--scene", "{tmp}/huge-int.json"], "huge-int.json"),
    ],
)
def test_huge_numbers_are_one_line(volvis, tmp_path, no_rendering, argv, named):
    (tmp_path / "inf.json").write_text(_scene_text("1e999"))
    (tmp_path / "huge-int.json").write_text(_scene_text(HUGE_INT))
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    source = [] if "--scene" in argv else ["--demo"]
    _one_error(volvis("render", *source, *argv, "-o", tmp_path / "x.png"), named)


@pytest.mark.parametrize("value", [HUGE_INT, "1e999", "1000000000", "[" * 10])
def test_huge_phantom_parameters_are_one_line(volvis, value):
    _one_error(volvis("info", "--phantom", "sphere", "--phantom-param", f"n={value}"), " n")


@pytest.mark.parametrize(
    "argv",
    [
        ["info", "{raw}", "--shape", "9" * 5000, "1", "1", "--dtype", "uint8"],
        ["animate", "--demo", "--frames", "9" * 40, "-o", "{tmp}/a.gif"],
        ["animate", "--demo", "--frames", "1000000000", "-o", "{tmp}/a.gif"],
        ["explore", "--demo", "--repeats", str(10**9), "-o", "{tmp}/report"],
    ],
)
def test_huge_counts_are_refused_before_any_work(volvis, tmp_path, no_rendering, argv):
    raw = tmp_path / "vol.raw"
    raw.write_bytes(bytes(64))
    argv = [a.replace("{tmp}", str(tmp_path)).replace("{raw}", str(raw)) for a in argv]
    _one_error(volvis(*argv))


# --- file names that are not UTF-8 ----------------------------------------------------------


@pytest.fixture
def undecodable(tmp_path) -> Path:
    """A small volume whose file name holds the byte 0xff (not UTF-8)."""
    path = Path(os.fsdecode(os.fsencode(str(tmp_path)) + b"/vol\xff.npy"))
    np.save(path, blob())
    return path


def test_a_file_name_that_is_not_utf8_is_read_and_shown_escaped(volvis, undecodable):
    result = volvis("info", undecodable)
    assert result.code == 0, result.err
    assert "vol\\udcff.npy" in result.out


def test_a_scene_cannot_record_a_file_name_that_is_not_utf8(volvis, undecodable, no_rendering):
    err = _one_error(volvis("render", undecodable, "-o", undecodable.with_suffix(".png")))
    assert "vol\\xff.npy: the file name is not valid UTF-8" in err


def test_an_output_name_that_is_not_utf8_is_written(volvis, tmp_path):
    out = Path(os.fsdecode(os.fsencode(str(tmp_path)) + b"/out\xff.png"))
    result = volvis("render", "--demo", "--mode", "mip", "--size", SIZE, "-o", out)
    assert result.code == 0, result.err
    assert os.path.exists(os.fsencode(str(tmp_path)) + b"/out\xff.png")


def test_a_file_name_that_is_not_utf8_prints_on_a_strict_terminal(undecodable):
    env = {**os.environ, "PYTHONIOENCODING": "utf-8:strict"}
    result = subprocess.run(
        [sys.executable, "-m", "volvis.cli", "info", undecodable],
        capture_output=True,
        env=env,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert b"vol\\udcff.npy" in result.stdout


# --- hostile PNGs ---------------------------------------------------------------------------


def _png_with_text(path: Path, key: str, text: str, *, zip: bool) -> Path:
    info = PngImagePlugin.PngInfo()
    info.add_itxt(key, text, zip=zip)
    Image.fromarray(np.zeros((4, 4, 3), dtype=np.uint8)).save(path, pnginfo=info)
    return path


@pytest.mark.parametrize("command", ["scene", "rerender"])
def test_an_oversize_png_text_chunk_is_one_line(volvis, tmp_path, no_rendering, command):
    big = _png_with_text(tmp_path / "big.png", "Comment", "x" * (2 * 2**20), zip=False)
    argv = [command, big] + (["-o", tmp_path / "out.png"] if command == "rerender" else [])
    _one_error(volvis(*argv), "big.png: a text chunk of")


def test_a_png_scene_that_inflates_too_far_is_one_line(volvis, tmp_path):
    bomb = _png_with_text(
        tmp_path / "bomb.png", SCENE_KEY, " " * (8 * MAX_SCENE_JSON_BYTES), zip=True
    )
    _one_error(volvis("scene", bomb), "bomb.png", f"{MAX_SCENE_JSON_BYTES:,} bytes")


def test_a_decompression_bomb_png_is_refused_before_rendering(volvis, tmp_path, no_rendering):
    scene = Scene(volume=VolumeReference(demo=True, sha256="0" * 64))
    bomb = tmp_path / "bomb.png"
    write_png(bomb, np.zeros((1, 1, 3), dtype=np.uint8), scene)
    data = bytearray(bomb.read_bytes())
    data[16:24] = (40000).to_bytes(4, "big") * 2  # IHDR width, height: 1.6 G pixels
    bomb.write_bytes(_with_ihdr_crc(bytes(data)))
    assert read_png_scene(bomb) == scene
    _one_error(volvis("rerender", bomb, "-o", tmp_path / "out.png"), "decompression bomb")
    assert [p.name for p in tmp_path.iterdir()] == ["bomb.png"]


def _with_ihdr_crc(png: bytes) -> bytes:
    """``png`` with the CRC of its IHDR chunk (bytes 12..29) recomputed."""
    crc = zlib.crc32(png[12:29]).to_bytes(4, "big")
    return png[:29] + crc + png[33:]


# --- warnings -------------------------------------------------------------------------------


def test_every_warning_is_one_line_and_library_noise_is_reworded_or_silenced(volvis, monkeypatch):
    real_facts = info_command.volume_facts

    def noisy_facts(*args, **kwargs):
        warnings.warn_explicit(
            "Invalid value for VR UI: '1.2.a'\nsecond line",
            UserWarning,
            "/usr/lib/python3/site-packages/pydicom/valuerep.py",
            42,
        )
        np.float32(3e38) * np.float32(10)  # numpy: RuntimeWarning, overflow
        warnings.warn("an old call", DeprecationWarning, stacklevel=1)
        warnings.warn("a change to come", FutureWarning, stacklevel=1)
        logging.getLogger("nibabel.global").warning("pixdim[1,2,3] should be positive\nmore")
        return real_facts(*args, **kwargs)

    monkeypatch.setattr(info_command, "volume_facts", noisy_facts)
    result = volvis("info", "--demo")
    assert result.code == 0, result.err
    assert result.err.splitlines() == [
        "volvis: warning: pydicom: Invalid value for VR UI: '1.2.a'",
        "volvis: warning: overflow encountered in scalar multiply",
        "volvis: warning: nibabel.global: pixdim[1,2,3] should be positive",
    ]
    handlers = logging.getLogger().handlers
    assert all(type(h).__name__ != "_OneLineLogHandler" for h in handlers), "removed after"


# --- the reader options the readers' messages name --------------------------------------------


def test_array_picks_one_array_of_an_npz(volvis, tmp_path):
    path = tmp_path / "two.npz"
    np.savez(path, ct=blob(), mask=blob()[::-1])
    assert "pick one with array=NAME" in _one_error(volvis("info", path))
    result = volvis("info", path, "--array", "mask", "--json")
    assert result.code == 0, result.err
    assert json.loads(result.out)["metadata"]["array"] == "mask"
    scene = json.loads(volvis("defaults", path, "--array", "mask").out)
    assert scene["volume"]["options"] == {"array": "mask"}


def test_index_picks_one_volume_of_a_nifti_series(volvis, tmp_path):
    series = np.stack([blob(), blob()[::-1]])
    path = write_nifti(tmp_path / "series.nii", series)
    assert "index=0..1" in _one_error(volvis("info", path))
    result = volvis("info", path, "--index", "1", "--json")
    assert result.code == 0, result.err
    assert json.loads(result.out)["sha256"] == read_volume(path, index=1).sha256
    _one_error(volvis("info", path, "--index", "-1"), "--index")


def test_series_picks_one_dicom_series(volvis, tmp_path):
    folder = tmp_path / "two"
    write_dicom_series(folder, blob((5, 4, 6)).astype(np.uint16))
    for index, path in enumerate(
        write_dicom_series(tmp_path / "b", blob((2, 4, 6)).astype(np.uint16), series_uid="1.2.3.9")
    ):
        path.rename(folder / f"b{index}.dcm")
    result = volvis("info", folder, "--json")
    assert result.code == 0, result.err
    assert json.loads(result.out)["shape_xyz"] == [6, 4, 5]
    assert result.err.count("\n") == 1 and result.err.startswith("volvis: warning: ")
    assert "series=UID" in result.err
    result = volvis("info", folder, "--series", "1.2.3.9", "--json")
    assert result.code == 0 and result.err == ""
    assert json.loads(result.out)["shape_xyz"] == [6, 4, 2]


@pytest.mark.parametrize(
    "option", [["--array", "a"], ["--index", "0"], ["--series", "1.2"], ["--allow-outside-folder"]]
)
def test_reader_options_apply_to_files_only(volvis, option):
    _one_error(volvis("info", "--demo", *option), "apply to files only", option[0])


def test_allow_outside_folder_reads_a_header_whose_data_lies_elsewhere(volvis, tmp_path):
    inside = tmp_path / "inside"
    inside.mkdir()
    (tmp_path / "outside.raw").write_bytes(blob().tobytes())
    nz, ny, nx = blob().shape
    header = inside / "h.mhd"
    header.write_text(
        f"NDims = 3\nDimSize = {nx} {ny} {nz}\nElementType = MET_UCHAR\n"
        "ElementDataFile = ../outside.raw\n"
    )
    assert "--allow-outside-folder" in _one_error(volvis("info", header))
    assert volvis("info", header, "--allow-outside-folder").code == 0
    result = volvis("defaults", header, "--allow-outside-folder")
    assert result.code == 0, result.err
    scene = json.loads(result.out)
    assert scene["volume"]["options"] == {}, "a scene never lifts the check"
    scene["volume"]["options"] = {"allow_outside_folder": True}
    hostile = tmp_path / "hostile.json"
    hostile.write_text(json.dumps(scene))
    _one_error(volvis("render", "--scene", hostile, "-o", tmp_path / "x.png"), "a scene may hold")


# --- output problems, found before any rendering ---------------------------------------------


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["render", "--demo", "-o", "{tmp}/folder.png"], ["folder.png: it is a folder"]),
        (["render", "--demo", "-o", "{tmp}/afile/x.png"], ["afile is a file, not a folder"]),
        (["render", "--demo", "-o", "{tmp}/missing/x.png"], ["missing does not exist"]),
        (["animate", "--demo", "-o", "{tmp}/folder.gif"], ["folder.gif: it is a folder"]),
        (["animate", "--demo", "-o", "{tmp}/afile/x.gif"], ["afile is a file"]),
        (["explore", "--demo", "-o", "{tmp}/afile"], ["afile: it is a file, not a folder"]),
        (["explore", "--demo", "-o", "{tmp}/afile/sub/r"], ["afile is a file, not a folder"]),
        (["defaults", "--demo", "-o", "{tmp}/folder.png"], ["it is a folder"]),
        (["schema", "-o", "{tmp}/missing/s.json"], ["missing does not exist"]),
    ],
)
def test_a_bad_output_is_one_error_before_any_work(volvis, tmp_path, no_rendering, argv, words):
    (tmp_path / "folder.png").mkdir()
    (tmp_path / "folder.gif").mkdir()
    (tmp_path / "afile").write_text("a file")
    err = _one_error(volvis(*(a.replace("{tmp}", str(tmp_path)) for a in argv)), *words)
    assert ".part" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile", "folder.gif", "folder.png"]


def test_a_read_only_folder_is_one_error_before_any_work(volvis, tmp_path, no_rendering):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o555)
    # root may write in a read-only folder, but not in sysfs (where files are not created)
    folder = Path("/sys") if os.access(locked, os.W_OK) else locked
    if not folder.is_dir():
        pytest.skip("this user may write in a read-only folder and there is no /sys")
    try:
        for argv in (
            ["render", "--demo", "-o", folder / "x.png"],
            ["explore", "--demo", "-o", folder / "report"],
        ):
            _one_error(volvis(*argv), "cannot write in the folder", str(folder))
    finally:
        locked.chmod(0o755)


# --- rerender onto its own image -------------------------------------------------------------


def test_rerender_onto_its_own_image_compares_with_the_pixels_it_had(volvis, npy_volume, tmp_path):
    image = tmp_path / "image.png"
    assert volvis("render", npy_volume, "--mode", "mip", "--size", SIZE, "-o", image).code == 0
    pixels, _ = read_png(image)
    altered = pixels.copy()
    altered[:5, :5, :3] = 255 - altered[:5, :5, :3]
    write_png(image, altered, read_png_scene(image))
    result = volvis("rerender", image, "-o", image)
    assert result.code == 1, result.err
    assert "differs from" in result.out and "in 25 pixels" in result.out
    np.testing.assert_array_equal(read_png(image)[0], pixels)
    again = volvis("rerender", image, "-o", image)
    assert again.code == 0 and "identical to" in again.out


# --- movies: streamed frames, SIGTERM ---------------------------------------------------------


#: Writes a 60-frame 512×512 GIF through ``write_movie`` with a stand-in renderer and prints how
#: far the resident memory grew from the second frame on, in bytes. It runs in a fresh process:
#: one that freed much memory before reuses it, and its resident size would hide any growth.
MOVIE_MEMORY_SCRIPT = """
import os, sys
import numpy as np
import volvis.render as engine
from volvis.model import RenderSettings
from volvis.report.movie import write_movie

SIDE, FRAMES = 512, 60
pattern = (np.add.outer(np.arange(SIDE), np.arange(SIDE)) % 64 * 4).astype(np.uint8)
resident = []


class Result:
    def __init__(self, rgba):
        self.rgba = rgba

    def rgba8(self):
        return self.rgba


def render(_volume, _settings, **_options):
    with open("/proc/self/statm") as stream:
        resident.append(int(stream.read().split()[1]) * os.sysconf("SC_PAGE_SIZE"))
    grey = np.roll(pattern, len(resident), axis=1)
    return Result(np.dstack([grey, grey, grey, np.full_like(grey, 255)]))


engine.render = render
write_movie(sys.argv[1], None, [RenderSettings()] * FRAMES, 24)
print(max(resident[1:]) - resident[1])
"""


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="needs Linux /proc")
def test_a_gif_movie_is_streamed_not_held_in_memory(tmp_path):
    movie = tmp_path / "m.gif"
    done = subprocess.run(
        [sys.executable, "-c", MOVIE_MEMORY_SCRIPT, movie],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    with Image.open(movie) as gif:
        assert gif.n_frames == 60
    held_bytes = 60 * 512 * 512  # one byte a pixel for each frame: the least a GIF kept holds
    grown_bytes = int(done.stdout)
    assert grown_bytes < held_bytes / 4, f"memory grew by {grown_bytes / 2**20:.0f} MiB"


def test_sigterm_stops_a_movie_and_leaves_no_file(tmp_path):
    movie = tmp_path / "out.gif"
    process = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "volvis.cli",
            "animate",
            "--demo",
            "--mode",
            "mip",
            "--size",
            "96x96",
            "--frames",
            "5000",
            "-o",
            movie,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 300  # the kernels may compile first
        while not any(p.name.endswith(".part.gif") and p.stat().st_size for p in _listed(tmp_path)):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "no frame was written"
            time.sleep(0.05)
        signalled = time.monotonic()
        process.send_signal(signal.SIGTERM)
        _, err = process.communicate(timeout=10)
        stopped_s = time.monotonic() - signalled
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 143, err
    assert stopped_s < 5
    assert err.decode().strip() == "volvis: terminated; nothing was written"
    assert list(tmp_path.iterdir()) == []


def _listed(folder: Path) -> list[Path]:
    """The files in ``folder`` (one removed while listed is left out)."""
    found = []
    for path in folder.iterdir():
        try:
            path.stat()
        except FileNotFoundError:
            continue
        found.append(path)
    return found


def test_a_frame_beyond_the_sample_cap_is_one_error_before_casting(volvis, tmp_path):
    out = tmp_path / "x.png"
    argv = ["render", "--demo", "--size", "16384x16384", "--zoom", "4"]
    result = volvis(*argv, "--set", "sampling.step_voxels=0.015625", "-o", out)
    _one_error(result, "ray samples", "raise sampling.step_voxels")
    assert not out.exists()
