"""Writers of small volume files in every supported format, for the reader tests."""

from __future__ import annotations

import bz2
import gzip
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

_FLD_TYPES = {
    "u1": "byte",
    "u2": "short",
    "i2": "short",
    "i4": "integer",
    "f4": "float",
    "f8": "double",
}


def ramp(shape_zyx: tuple[int, int, int] = (4, 3, 5), dtype: str = "u1") -> np.ndarray:
    """A non-constant test volume whose voxels are all different (modulo the dtype)."""
    return (np.arange(np.prod(shape_zyx)) % 200).reshape(shape_zyx).astype(dtype)


def write_fld(
    path: Path,
    data: np.ndarray,
    *,
    extra: str = "",
    trailer: bytes = b"",
    newline: str = "\n",
    extent: tuple[list[float], list[float]] | None = None,
) -> Path:
    """An inline AVS field file holding ``data`` ([z, y, x]) little-endian."""
    nz, ny, nx = data.shape
    lines = [
        "# AVS field file (written by the volvis tests)",
        "# a comment line",
        "ndim = 3   # spaces around the equals sign",
        f"dim1={nx}",
        f"dim2={ny}",
        f"dim3={nz}",
        "nspace=3",
        "veclen=1",
        f"data={_FLD_TYPES[data.dtype.str[1:]]}\t# a tab before the comment",
        "field=uniform",
    ]
    if extent is not None:
        lines += [
            "min_ext=" + " ".join(map(str, extent[0])),
            "max_ext=" + " ".join(map(str, extent[1])),
        ]
    if extra:
        lines += extra.split("\n")
    text = newline.join(lines) + newline
    body = data.astype(data.dtype.newbyteorder("<")).tobytes()
    path.write_bytes(text.encode() + b"\x0c\x0c" + body + trailer)
    return path


def write_nrrd(path: Path, data: np.ndarray, *, fields: str = "", encoding: str = "raw") -> Path:
    """An attached-header NRRD file holding ``data`` ([z, y, x]) little-endian, encoded as
    :func:`nrrd_body` does."""
    nz, ny, nx = data.shape
    names = {
        "u1": "uint8",
        "u2": "uint16",
        "i2": "int16",
        "i4": "int32",
        "f4": "float",
        "f8": "double",
    }
    header = (
        f"NRRD0004\n# written by the volvis tests\ntype: {names[data.dtype.str[1:]]}\n"
        f"dimension: 3\nsizes: {nx} {ny} {nz}\nendian: little\nencoding: {encoding}\n"
        + (f"{fields}\n" if fields else "")
        + "\n"
    )
    path.write_bytes(header.encode() + nrrd_body(data, encoding))
    return path


def nrrd_body(data: np.ndarray, encoding: str = "raw") -> bytes:
    """``data`` encoded as NRRD stores it: little-endian ``raw``, ``gzip``, ``bzip2`` or
    ``ascii`` (one value a line)."""
    if encoding == "ascii":
        return "".join(f"{value}\n" for value in data.ravel().tolist()).encode()
    body = data.astype(data.dtype.newbyteorder("<")).tobytes()
    packers = {"raw": bytes, "gzip": gzip.compress, "bzip2": bz2.compress}
    return packers[encoding](body)


def write_mhd(
    path: Path, data: np.ndarray, *, fields: str = "", raw_name: str | None = None
) -> Path:
    """A ``.mhd`` header plus its ``.raw`` data file (little-endian)."""
    nz, ny, nx = data.shape
    types = {
        "u1": "MET_UCHAR",
        "u2": "MET_USHORT",
        "i2": "MET_SHORT",
        "f4": "MET_FLOAT",
        "f8": "MET_DOUBLE",
    }
    raw_name = raw_name or path.with_suffix(".raw").name
    header = (
        f"ObjectType = Image\nNDims = 3\nDimSize = {nx} {ny} {nz}\n{fields}"
        f"ElementType = {types[data.dtype.str[1:]]}\nElementDataFile = {raw_name}\n"
    )
    path.write_text(header)
    (path.parent / raw_name).write_bytes(data.astype(data.dtype.newbyteorder("<")).tobytes())
    return path


def write_nifti(
    path: Path, data: np.ndarray, *, zooms=(1.0, 1.0, 1.0), slope=None, inter=None, units=None
) -> Path:
    """A NIfTI-1 file of ``data`` ([z, y, x], stored [x, y, z] as NIfTI wants); ``units`` is
    the spatial unit nibabel names ("mm", "micron", …)."""
    import nibabel

    image = nibabel.Nifti1Image(np.ascontiguousarray(data.T), np.diag([*zooms, 1.0]))
    image.header.set_zooms((*zooms, 1.0)[: data.ndim])
    if slope is not None:
        image.header.set_slope_inter(slope, inter)
    if units is not None:
        image.header.set_xyzt_units(xyz=units)
    nibabel.save(image, str(path))
    return path


def write_dicom_series(
    folder: Path,
    data: np.ndarray,
    *,
    slope: float = 1.0,
    intercept: float = -1000.0,
    spacing: tuple[float, float, float] = (0.5, 0.75, 2.0),
    order: list[int] | None = None,
    series_uid: str | None = None,
    positions: bool = True,
    first_instance: int = 1,
) -> list[Path]:
    """One single-frame CT file per z slice of ``data`` (stored uint16, 12 bits)."""
    from pydicom.dataset import Dataset, FileMetaDataset
    from pydicom.uid import CTImageStorage, ExplicitVRLittleEndian, generate_uid

    folder.mkdir(parents=True, exist_ok=True)
    series_uid = series_uid or generate_uid()
    order = list(range(data.shape[0])) if order is None else order
    files = []
    for file_number, z in enumerate(order):
        meta = FileMetaDataset()
        meta.MediaStorageSOPClassUID = CTImageStorage
        meta.MediaStorageSOPInstanceUID = generate_uid()
        meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds = Dataset()
        ds.file_meta = meta
        ds.SOPClassUID = CTImageStorage
        ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
        ds.SeriesInstanceUID = series_uid
        ds.Modality = "CT"
        ds.Rows, ds.Columns = data.shape[1], data.shape[2]
        ds.PixelSpacing = [spacing[1], spacing[0]]
        ds.SliceThickness = spacing[2]
        if positions:
            ds.ImageOrientationPatient = [1, 0, 0, 0, 1, 0]
            ds.ImagePositionPatient = [-10.0, 20.0, 100.0 + z * spacing[2]]
        ds.InstanceNumber = first_instance + z
        ds.SamplesPerPixel = 1
        ds.PhotometricInterpretation = "MONOCHROME2"
        ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 16, 12, 11, 0
        ds.RescaleSlope, ds.RescaleIntercept = slope, intercept
        ds.PixelData = data[z].astype("<u2").tobytes()
        file = folder / f"slice{file_number:03d}.dcm"
        ds.save_as(file, enforce_file_format=True)
        files.append(file)
    return files


def write_tiff(path: Path, data: np.ndarray, **kwargs) -> Path:
    """A (multi-page) TIFF, grey unless ``photometric`` says otherwise."""
    import tifffile

    tifffile.imwrite(path, data, **{"photometric": "minisblack", **kwargs})
    return path


def write_npy(path: Path, data: np.ndarray) -> Path:
    np.save(path, data)
    return path


def write_raw(folder: Path, data: np.ndarray, stem: str = "vol") -> Path:
    """``stem_XxYxZ_dtype.raw``, the open SciVis naming."""
    nz, ny, nx = data.shape
    path = folder / f"{stem}_{nx}x{ny}x{nz}_{data.dtype.name}.raw"
    path.write_bytes(data.astype(data.dtype.newbyteorder("<")).tobytes())
    return path


def write_tuwien(path: Path, data: np.ndarray) -> Path:
    nz, ny, nx = data.shape
    path.write_bytes(np.array([nx, ny, nz], "<u2").tobytes() + data.astype("<u2").tobytes())
    return path


@pytest.fixture
def files() -> SimpleNamespace:
    """The writers above, as ``files.fld(path, data)`` etc."""
    return SimpleNamespace(
        ramp=ramp,
        fld=write_fld,
        nrrd=write_nrrd,
        nrrd_body=nrrd_body,
        mhd=write_mhd,
        nifti=write_nifti,
        dicom=write_dicom_series,
        tiff=write_tiff,
        npy=write_npy,
        raw=write_raw,
        tuwien=write_tuwien,
    )
