"""Hostile files: headers that lie about sizes, decompression bombs, broken series.

Every file is built here. A case that would make a naive reader allocate or inflate gigabytes is
read in a fresh interpreter, whose peak memory (libraries included) and wall time are bounded: it
must be refused (or read as the small image it is) at the cost of a few bytes. The peak is
``VmHWM`` of ``/proc/self/status`` where there is one: Linux carries ``ru_maxrss`` over from the
process that forked the interpreter (pytest, hundreds of MiB), ``VmHWM`` starts afresh at exec.
"""

from __future__ import annotations

import gzip
import io
import re
import struct
import subprocess
import sys
import time
import warnings
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from volvis.data import make_phantom
from volvis.io import VolumeReadError, VolumeReadWarning, read_volume
from volvis.io.dicom import FORMAT as DICOM_FORMAT

#: Peak memory of the interpreter reading a hostile file, MiB (importing the readers is ~130).
PEAK_LIMIT_MIB = 200
#: Wall time of that interpreter, start-up included, seconds.
WALL_LIMIT_S = 30
#: Zeros in one chunk of a bomb (a bomb repeats it).
BOMB_CHUNK_BYTES = 16 * 2**20
#: What every bomb inflates to: gigabytes.
BOMB_BYTES = 2 * 2**30


@dataclass
class Outcome:
    """What a fresh interpreter printed, and what it cost."""

    stdout: str
    stderr: str
    peak_mib: float
    wall_s: float

    def assert_cheap(self) -> None:
        assert self.peak_mib < PEAK_LIMIT_MIB, self
        assert self.wall_s < WALL_LIMIT_S, self
        assert "Traceback" not in self.stderr, self.stderr


def _isolated(statement: str) -> Outcome:
    """Run ``statement`` in a fresh interpreter: ``REFUSED <message>`` for a ValueError (a
    VolumeReadError among them), ``DONE <value>`` otherwise, and its peak memory."""
    code = (
        "import re, resource\n"
        "try:\n"
        f"    print('DONE', {statement})\n"
        "except ValueError as error:\n"
        "    print('REFUSED', error)\n"
        "print('MAXRSS_KIB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
        "try:\n"
        "    status = open('/proc/self/status').read()\n"
        "    print('PEAK_KIB', re.search(r'VmHWM:\\s*(\\d+)', status)[1])\n"
        "except (OSError, TypeError):\n"
        "    print('PEAK_KIB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
    )
    start = time.perf_counter()
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    wall_s = time.perf_counter() - start
    peak_kib = int(re.search(r"PEAK_KIB (\d+)", result.stdout)[1])
    return Outcome(result.stdout, result.stderr, peak_kib / 1024, wall_s)


def _read_isolated(path: Path, **options) -> Outcome:
    return _isolated(
        f"__import__('volvis.io').io.read_volume({str(path)!r}, **{options!r}).shape_xyz"
    )


def _refused(outcome: Outcome, pattern: str) -> None:
    outcome.assert_cheap()
    assert re.search(rf"REFUSED .*(?:{pattern})", outcome.stdout), outcome.stdout


# --------------------------------------------------------------------------- bomb builders


def _gzip_zeros(count: int) -> bytes:
    """gzip members that inflate to ``count`` zero bytes (a multiple of the chunk), cheaply."""
    member = gzip.compress(bytes(BOMB_CHUNK_BYTES), 9)
    return member * (count // BOMB_CHUNK_BYTES)


def _raw_deflate(head: bytes, zeros: int) -> bytes:
    """Raw deflate data inflating to ``head`` and then ``zeros`` zero bytes (a multiple of the
    chunk): a full flush resets the compressor, so one compressed chunk repeats."""
    compressor = zlib.compressobj(9, zlib.DEFLATED, -15)
    start = compressor.compress(head) + compressor.flush(zlib.Z_FULL_FLUSH)
    chunk = compressor.compress(bytes(BOMB_CHUNK_BYTES)) + compressor.flush(zlib.Z_FULL_FLUSH)
    return start + chunk * (zeros // BOMB_CHUNK_BYTES) + compressor.flush()


def _zip_one_member(path: Path, name: str, packed: bytes, *, size: int, crc: int) -> Path:
    """A zip archive of one deflated member whose directory says it inflates to ``size`` bytes
    with CRC-32 ``crc`` (whatever ``packed`` really holds)."""
    encoded = name.encode()
    local = struct.pack(
        "<4s5H3L2H", b"PK\x03\x04", 20, 0, 8, 0, 0, crc, len(packed), size, len(encoded), 0
    )
    central = struct.pack(
        "<4s6H3L5H2L",
        b"PK\x01\x02",
        20,
        20,
        0,
        8,
        0,
        0,
        crc,
        len(packed),
        size,
        len(encoded),
        0,
        0,
        0,
        0,
        0,
        0,
    )
    directory = central + encoded
    end = struct.pack(
        "<4s4H2LH",
        b"PK\x05\x06",
        0,
        0,
        1,
        1,
        len(directory),
        len(local) + len(encoded) + len(packed),
        0,
    )
    path.write_bytes(local + encoded + packed + directory + end)
    return path


def _npy_bytes(data: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, data)
    return buffer.getvalue()


def _npy_header(shape: tuple[int, ...], descr: str = "<f8") -> bytes:
    """A version 1.0 ``.npy`` header declaring ``shape`` (no data after it)."""
    text = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape!r}, }}".encode()
    text += b" " * (-(len(text) + 11) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + len(text).to_bytes(2, "little") + text


def _nifti_header(shape: tuple[int, ...], dtype: str = "<i2") -> bytes:
    """A NIfTI-1 single-file header (and the 4 extension bytes) declaring ``shape``."""
    import nibabel

    header = nibabel.Nifti1Header()
    header.set_data_dtype(np.dtype(dtype))
    header.set_data_shape(shape)
    header["vox_offset"] = 352
    return header.binaryblock + bytes(4)


def _small_image(shape_zyx=(4, 4, 4), dtype="u1") -> np.ndarray:
    return (np.arange(np.prod(shape_zyx)) % 200).reshape(shape_zyx).astype(dtype)


# --------------------------------------------------------------------------- NIfTI


def test_a_4_kb_nii_gz_claiming_2000_cubed_int16_is_refused(tmp_path):
    path = tmp_path / "huge.nii.gz"
    path.write_bytes(gzip.compress(_nifti_header((2000, 2000, 2000)) + bytes(1000)))
    assert path.stat().st_size < 4096  # its header asks for 16 GB
    _refused(_read_isolated(path), "inflate to at most|memory free for it now")


def test_a_nii_gz_bomb_behind_a_small_header_is_refused(tmp_path):
    image = _small_image(dtype="i2")
    head = gzip.compress(_nifti_header((4, 4, 4)) + image.T.tobytes(order="C"))
    path = tmp_path / "bomb.nii.gz"
    path.write_bytes(head + _gzip_zeros(BOMB_BYTES))
    assert path.stat().st_size < 8 * 2**20  # and it inflates to more than 2 GB
    _refused(_read_isolated(path), "inflates to more than the 480 bytes the header declares")


def test_a_nii_gz_whose_vox_offset_skips_a_gigabyte_costs_no_gigabyte(tmp_path):
    header = bytearray(_nifti_header((4, 4, 4)))
    header[108:112] = np.array([2**30], "<f4").tobytes()  # vox_offset: 1 GiB in
    packed = _raw_deflate(bytes(header), 2**30)  # one gzip member: no boundaries to stop at
    padding = bytes(2**16)  # after the member, so that deflate's ratio allows the offset
    path = tmp_path / "far.nii.gz"
    path.write_bytes(b"\x1f\x8b\x08\x00\x00\x00\x00\x00\x00\x03" + packed + padding)
    _read_isolated(path).assert_cheap()


# --------------------------------------------------------------------------- NumPy .npz


def test_an_npz_member_claiming_10_to_the_12_elements_is_refused(tmp_path):
    path = tmp_path / "huge.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("arr_0.npy", _npy_header((10**12,)) + bytes(64))
    _refused(_read_isolated(path), "memory free for it now|needs 8,000,000,000,000 bytes")


def test_an_npz_bomb_whose_directory_tells_its_size_is_refused_before_inflating(tmp_path):
    head = _npy_bytes(_small_image())
    packed = _raw_deflate(head, BOMB_BYTES)
    path = _zip_one_member(
        tmp_path / "bomb.npz", "arr_0.npy", packed, size=len(head) + BOMB_BYTES, crc=0
    )
    _refused(_read_isolated(path), "size mismatch: the array 'arr_0.npy' \\(4×4×4 uint8\\)")


def test_an_npz_bomb_whose_directory_lies_is_read_no_further_than_declared(tmp_path):
    head = _npy_bytes(_small_image())
    packed = _raw_deflate(head, BOMB_BYTES)
    path = _zip_one_member(
        tmp_path / "liar.npz", "arr_0.npy", packed, size=len(head), crc=zlib.crc32(head)
    )
    outcome = _read_isolated(path)
    outcome.assert_cheap()
    assert "DONE (4, 4, 4)" in outcome.stdout, outcome.stdout


def test_an_npz_of_too_many_members_is_refused_before_listing_them(tmp_path):
    path = tmp_path / "many.npz"
    with zipfile.ZipFile(path, "w") as archive:
        for number in range(1001):
            archive.writestr(f"m{number}.npy", b"")
    with pytest.raises(VolumeReadError, match="lists 1,001 members"):
        read_volume(path)


def test_an_npz_member_compressed_with_bzip2_is_refused(tmp_path):
    path = tmp_path / "bz.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_BZIP2) as archive:
        archive.writestr("arr_0.npy", _npy_bytes(_small_image()))
    with pytest.raises(VolumeReadError, match=r"compressed with method 12; .* stored or deflated"):
        read_volume(path)


# --------------------------------------------------------------------------- TIFF


def _tiff_claiming(path: Path, width: int, length: int, **kwargs) -> Path:
    """An 8×8 TIFF whose tags then claim ``width``×``length`` pixels."""
    import tifffile

    tifffile.imwrite(path, _small_image((8, 8)), photometric="minisblack", **kwargs)
    with tifffile.TiffFile(path, mode="r+") as tif:
        tif.pages[0].tags["ImageWidth"].overwrite(width)
        tif.pages[0].tags["ImageLength"].overwrite(length)
    return path


def test_a_tiny_tiff_claiming_100000_squared_pixels_is_refused(tmp_path):
    path = _tiff_claiming(tmp_path / "huge.tif", 100_000, 100_000)
    assert path.stat().st_size < 4096
    _refused(
        _read_isolated(path),
        "truncated: the TIFF pages declare 100000×100000 uint8|memory free for it now",
    )


def test_a_tiny_deflate_tiff_claiming_more_than_deflate_can_hold_is_refused(tmp_path):
    path = _tiff_claiming(tmp_path / "packed.tif", 30_000, 30_000, compression="zlib")
    _refused(_read_isolated(path), "data decode to at most|memory free for it now")


def test_a_deflate_strip_inflating_to_gigabytes_is_refused(tmp_path):
    import tifffile

    path = tmp_path / "strip.tif"
    tifffile.imwrite(path, _small_image((64, 64)), photometric="minisblack", compression="zlib")
    strip = b"\x78\xda" + _raw_deflate(b"", BOMB_BYTES) + bytes(4)  # zlib wrapper, no checksum
    with open(path, "ab") as stream:
        offset = stream.tell()
        stream.write(strip)
    with tifffile.TiffFile(path, mode="r+") as tif:
        tif.pages[0].tags["StripOffsets"].overwrite(offset)
        tif.pages[0].tags["StripByteCounts"].overwrite(len(strip))
    _refused(_read_isolated(path), "inflates to more than the 4,096 bytes its tags allow")


def test_a_folder_of_slices_beyond_the_memory_is_refused_before_decoding(
    tmp_path, files, monkeypatch
):
    for z in range(3):
        files.tiff(tmp_path / f"s{z}.tif", _small_image((8, 8)) + z)
    from volvis.model.memory import MEMORY_HEADROOM_MIN_BYTES

    monkeypatch.setattr(
        "volvis.model.memory.available_memory_bytes", lambda: MEMORY_HEADROOM_MIN_BYTES + 100
    )
    with pytest.raises(VolumeReadError, match=r"dims 3×8×8 of uint8 need 192 B, more than the 100"):
        read_volume(tmp_path)


def test_a_folder_slice_declaring_another_size_is_refused_before_it_is_decoded(tmp_path, files):
    files.tiff(tmp_path / "s1.tif", _small_image((8, 8)))
    _tiff_claiming(tmp_path / "s2.tif", 100_000, 100_000)
    with pytest.raises(VolumeReadError, match=r"s2\.tif: slice of 100000×100000 uint8"):
        read_volume(tmp_path)


def test_damage_tifffile_logs_is_an_error_and_is_not_printed(tmp_path, files, capfd):
    path = files.tiff(tmp_path / "cut.tif", _small_image((8, 16, 16), "u2"))
    path.write_bytes(path.read_bytes()[:-2000])
    with pytest.raises(VolumeReadError, match=r"cut\.tif"):
        read_volume(path)
    assert capfd.readouterr().err == ""


# --------------------------------------------------------------------------- DICOM


def _ct(files, shape=(5, 8, 8)) -> np.ndarray:
    return (files.ramp(shape, "u2") * 20) % 4096


def test_a_truncated_slice_is_refused_naming_its_file_instance_and_position(tmp_path, files):
    paths = files.dicom(tmp_path / "ct", _ct(files, (5, 64, 64)))
    paths[2].write_bytes(paths[2].read_bytes()[:-300])
    with pytest.raises(VolumeReadError) as caught:
        read_volume(tmp_path / "ct")
    assert caught.value.path == str(paths[2])
    assert re.match(
        r"truncated \(instance 3, position \[-10\.0, 20\.0, 104\.0\] mm\): 64×64 pixels × "
        r"1 frame\(s\) of 16 bits need 8,192 bytes of pixel data, but the file holds 7,892; "
        r"allow_gaps=True",
        caught.value.problem,
    )


def test_an_empty_slice_file_is_refused_naming_it(tmp_path, files):
    paths = files.dicom(tmp_path / "ct", _ct(files))
    paths[4].write_bytes(b"")  # the last slice: no gap shows it
    with pytest.raises(VolumeReadError, match=r"slice004\.dcm: the file is empty"):
        read_volume(tmp_path / "ct")


def test_an_empty_file_of_another_kind_beside_a_series_is_ignored(tmp_path, files):
    files.dicom(tmp_path / "ct", _ct(files))
    (tmp_path / "ct" / "notes.txt").write_bytes(b"")
    assert read_volume(tmp_path / "ct").shape_xyz == (8, 8, 5)


def test_a_missing_slice_is_a_gap_named_by_its_neighbours(tmp_path, files):
    paths = files.dicom(tmp_path / "ct", _ct(files))
    paths[2].unlink()
    with pytest.raises(
        VolumeReadError,
        match=r"a slice is missing between slice001\.dcm \(instance 2, position \[-10\.0, 20\.0, "
        r"102\.0\] mm\) and slice003\.dcm \(instance 4, .*\): they lie 4 mm apart",
    ):
        read_volume(tmp_path / "ct")


def test_allow_gaps_reads_a_series_without_its_broken_slice_with_warnings(tmp_path, files):
    stored = _ct(files, (5, 64, 64))
    paths = files.dicom(tmp_path / "ct", stored)
    paths[2].write_bytes(paths[2].read_bytes()[:-300])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        volume = read_volume(tmp_path / "ct", allow_gaps=True)
    messages = [str(w.message) for w in caught if w.category is VolumeReadWarning]
    assert any("slice002.dcm: truncated" in m and "left out" in m for m in messages)
    assert any("a slice is missing between slice001.dcm" in m for m in messages)
    assert not any("slice distances vary" in m for m in messages)  # the gap explains them
    np.testing.assert_array_equal(volume.data, np.delete(stored, 2, axis=0).astype(np.int16) - 1000)
    assert "allow_gaps" in DICOM_FORMAT.options and "series" in DICOM_FORMAT.options


def test_a_multi_frame_header_claiming_100000_frames_is_refused(tmp_path, files):
    import pydicom

    path = files.dicom(tmp_path / "mf", _ct(files, (1, 64, 64)))[0]
    dataset = pydicom.dcmread(path)
    dataset.NumberOfFrames = 100_000  # 819 MB of pixels declared, 8 KB stored
    dataset.save_as(path)
    _refused(_read_isolated(path), r"100000 frame\(s\) of 16 bits need 819,200,000 bytes")


def test_pydicom_warnings_are_volume_read_warnings_once_and_not_printed(tmp_path, files, capfd):
    import pydicom

    paths = files.dicom(tmp_path / "ct", _ct(files, (3, 8, 8)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pydicom warns as the bad value is set, too
        for path in paths:
            dataset = pydicom.dcmread(path)
            dataset.SeriesDescription = "x" * 70  # LO holds at most 64 characters
            dataset.save_as(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        read_volume(tmp_path / "ct")
    assert [w.category for w in caught] == [VolumeReadWarning]
    assert "pydicom: The value length (70) exceeds the maximum length of 64" in str(
        caught[0].message
    )
    assert capfd.readouterr().err == ""


def test_the_series_option_is_named_when_its_uid_is_not_found(tmp_path, files):
    files.dicom(tmp_path / "ct", _ct(files), series_uid="1.2.3")
    with pytest.raises(
        VolumeReadError,
        match=r"no images of series '9' \(option series=UID, --series UID\).*1\.2\.3 \(5 images\)",
    ):
        read_volume(tmp_path / "ct", series="9")


# --------------------------------------------------------------------------- phantoms


@pytest.mark.parametrize(
    ("name", "params"),
    [("sphere", {"n": 10**9}), ("ramp", {"shape_xyz": (4096, 4096, 4096)})],
)
def test_absurd_phantom_sizes_are_refused_before_allocating(name, params):
    outcome = _isolated(f"__import__('volvis.data').data.make_phantom({name!r}, **{params!r})")
    _refused(outcome, "must be in|too large")


@pytest.mark.parametrize("n", [10**9, -1, 1.5, True, 1e999])
def test_absurd_phantom_n_is_a_clear_value_error(n):
    with pytest.raises(ValueError, match=r"^n must be (an integer|in \[2, 512\]), got"):
        make_phantom("sphere", n=n)
