"""Atomic writes (volvis.io.scenes.atomic_output): modes and links kept, messages name files."""

from __future__ import annotations

import errno
import os

import pytest

from volvis.io.scenes import atomic_output, write_atomically


def _names(folder) -> list[str]:
    return sorted(path.name for path in folder.iterdir())


@pytest.mark.parametrize(("name", "mode"), [("image.png", 0o640), ("scene.json", 0o444)])
def test_a_replaced_file_keeps_its_permission_bits(tmp_path, name, mode):
    path = tmp_path / name
    path.write_bytes(b"old")
    os.chmod(path, mode)
    write_atomically(path, b"new")
    assert path.read_bytes() == b"new"
    assert path.stat().st_mode & 0o7777 == mode


def test_writing_through_a_symlink_replaces_its_target_and_keeps_the_link(tmp_path):
    real_folder = tmp_path / "real"
    real_folder.mkdir()
    target = real_folder / "movie.gif"
    target.write_bytes(b"old")
    os.chmod(target, 0o600)
    link = tmp_path / "link.gif"
    link.symlink_to(target)
    write_atomically(link, b"new")
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_bytes() == b"new"
    assert target.stat().st_mode & 0o7777 == 0o600
    assert _names(real_folder) == ["movie.gif"] and _names(tmp_path) == ["link.gif", "real"]


def test_a_dangling_symlink_gets_its_target_written(tmp_path):
    link = tmp_path / "out.png"
    link.symlink_to(tmp_path / "made.png")
    write_atomically(link, b"data")
    assert link.is_symlink() and (tmp_path / "made.png").read_bytes() == b"data"


def test_a_folder_is_refused_before_the_body_runs(tmp_path):
    folder = tmp_path / "out.png"
    folder.mkdir()
    ran = []
    with pytest.raises(IsADirectoryError) as error, atomic_output(folder):
        ran.append(True)
    assert not ran
    assert error.value.filename == str(folder)
    assert _names(tmp_path) == ["out.png"] and _names(folder) == []


def test_a_missing_folder_is_named_not_the_temporary_file(tmp_path):
    path = tmp_path / "missing" / "out.png"
    with pytest.raises(OSError) as error, atomic_output(path):
        pass
    assert error.value.filename == str(path)
    assert ".part" not in str(error.value)


def test_an_oserror_about_the_temporary_file_names_the_target(tmp_path):
    path = tmp_path / "movie.mp4"
    with pytest.raises(OSError) as error, atomic_output(path) as temp:
        raise OSError(errno.ENOSPC, "No space left on device", str(temp))
    assert error.value.errno == errno.ENOSPC
    assert error.value.filename == str(path) and ".part" not in str(error.value)
    with pytest.raises(OSError) as error, atomic_output(path) as temp:
        raise OSError(f"ffmpeg could not write {temp}")
    assert str(error.value) == f"ffmpeg could not write {path}"
    assert _names(tmp_path) == []


def test_an_interrupted_write_through_a_symlink_leaves_the_target_and_no_temporary(tmp_path):
    target = tmp_path / "real.gif"
    target.write_bytes(b"old")
    link = tmp_path / "link.gif"
    link.symlink_to(target)
    with pytest.raises(KeyboardInterrupt), atomic_output(link) as temp:
        assert temp.parent == tmp_path and temp.name.startswith(".real.gif.")
        temp.write_bytes(b"half")
        raise KeyboardInterrupt
    assert target.read_bytes() == b"old" and link.is_symlink()
    assert _names(tmp_path) == ["link.gif", "real.gif"]
