"""Every real scan in ../shared/data reads with the dims, type, spacing and values of its README."""

from __future__ import annotations

import hashlib
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from tests.conftest import shared_folder

from volvis.io import VolumeReadWarning, read_volume

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"

pytestmark = pytest.mark.data


@dataclass(frozen=True)
class Scan:
    """What ../shared/data/README.md says about one data set."""

    path: str
    format: str
    shape_xyz: tuple[int, int, int]
    dtype: str
    spacing: tuple[float, float, float]
    value_range: tuple[float, float]
    #: Mean voxel value as the README rounds it (the tolerance follows its digits).
    mean: str | None = None
    zero_fraction: float | None = None
    #: SHA-256 of the voxel bytes (little-endian, x fastest) where the README gives it.
    sha256: str | None = None


SCANS = [
    Scan("pig8.fld", "AVS field", (256, 256, 180), "uint8", (511 / 255, 511 / 255, 359 / 179),
         (0, 255), mean="15.6", zero_fraction=0.187),
    Scan("tooth_open_scivis/tooth_103x94x161_uint8.raw", "raw", (103, 94, 161), "uint8",
         (1, 1, 1), (0, 255), mean="103",
         sha256="1ae7d4681ad9b58c3778af0742f3c585354625a6aed232a181c93c669522172e"),
    Scan("headsq_vtk/quarter.nhdr", "NRRD", (64, 64, 93), "int16", (3.2, 3.2, 1.5), (0, 3926),
         sha256="74011a3339b1a56ca85c8c6920a46c0f80bddcc660bd9f78512888e06c496ce3"),
    Scan("teddybear_volvis/Teddybear.mhd", "MetaImage", (128, 128, 62), "uint8", (2.8, 2.8, 5),
         (1, 255), sha256="644c7250d0954fd5706cb07142df39893b4133b1339d9e5c2d6efc6be590683c"),
    Scan("head_tuwien/head_128x128x112.dat", "TU Wien dat", (128, 128, 112), "uint16", (1, 1, 1),
         (0, 3272)),
    Scan("stent_imageio/stent.npz", "NumPy", (128, 128, 256), "int16", (1, 1, 1), (0, 2000),
         mean="35.4", zero_fraction=0.736),
    Scan("pancreas_ct_dicom", "DICOM series", (512, 512, 134), "int16",
         (1.07421875, 1.07421875, 3.0), (-1000, 1988), mean="-710"),
    Scan("bonsai_scivis/bonsai.nhdr", "NRRD", (256, 256, 256), "uint8", (1, 1, 1), (0, 255),
         mean="13.7", zero_fraction=0.797),
    Scan("teapot_scivis/BostonTeapot.nhdr", "NRRD", (256, 256, 178), "uint8", (1, 1, 1),
         (0, 255), mean="6.4"),
]  # fmt: skip


@pytest.fixture(scope="module")
def data_folder() -> Path:
    """The shared data folder; a failure in CI when it is missing, a skip elsewhere."""
    return shared_folder(DATA, "the real scans")


def _read(path: Path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", VolumeReadWarning)
        return read_volume(path)


@pytest.mark.parametrize("scan", SCANS, ids=[s.path.split("/")[0] for s in SCANS])
def test_scan_matches_its_readme(data_folder, scan):
    volume = _read(data_folder / scan.path)
    assert volume.metadata["format"] == scan.format
    assert volume.shape_xyz == scan.shape_xyz
    assert volume.data.dtype == np.dtype(scan.dtype)
    assert volume.spacing == pytest.approx(scan.spacing, rel=1e-6)
    assert volume.value_range == scan.value_range
    if scan.mean is not None:
        decimals = len(scan.mean.partition(".")[2])
        tolerance = 0.5 * 10.0**-decimals + 1e-9
        assert float(volume.data.mean()) == pytest.approx(float(scan.mean), abs=tolerance)
    if scan.zero_fraction is not None:
        assert float(np.mean(volume.data == 0)) == pytest.approx(scan.zero_fraction, abs=0.0006)
    if scan.sha256 is not None:
        little_endian = volume.data.astype(volume.data.dtype.newbyteorder("<"), copy=False)
        assert hashlib.sha256(little_endian.tobytes()).hexdigest() == scan.sha256


def test_teddybear_warns_about_its_wrong_channel_count(data_folder):
    with pytest.warns(VolumeReadWarning, match="ElementNumberOfChannels = 4"):
        read_volume(data_folder / "teddybear_volvis/Teddybear.mhd")


def test_pig8_inline_data_ends_before_the_trailer(data_folder):
    path = data_folder / "pig8.fld"
    volume = read_volume(path)
    raw = path.read_bytes()
    start = raw.index(b"\x0c\x0c") + 2
    assert volume.data.tobytes() == raw[start : start + 256 * 256 * 180]
    assert len(raw) - start - volume.nbytes == 24  # the trailer the reader skipped


def test_pancreas_slices_are_sorted_along_z(data_folder):
    folder = data_folder / "pancreas_ct_dicom"
    volume = read_volume(folder)
    assert volume.origin[2] == pytest.approx(85.91)  # the most caudal slice comes first
    import pydicom

    first_file = pydicom.dcmread(folder / "1-001.dcm")  # z 484.91, the most cranial slice
    expected = first_file.pixel_array.astype(np.int16) - 1000
    np.testing.assert_array_equal(volume.data[-1], expected)


def test_one_dicom_file_reads_its_whole_series(data_folder):
    volume = read_volume(data_folder / "pancreas_ct_dicom" / "1-067.dcm")
    assert volume.shape_xyz == (512, 512, 134)
