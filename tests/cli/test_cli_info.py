"""``volvis info``: the facts of a volume, as text or JSON; bad files are one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest
from tests.cli.conftest import blob

from volvis.model import Volume


def test_info_json_has_the_documented_keys(volvis, npy_volume):
    result = volvis("info", npy_volume, "--json")
    assert result.code == 0, result.err
    facts = json.loads(result.out)
    data = blob()
    assert facts["format"] and facts["format"] != "unknown"
    assert facts["shape_xyz"] == [22, 18, 14]
    assert facts["dtype"] == "uint8"
    assert facts["spacing_xyz"] == [1.0, 1.0, 1.0]
    assert (facts["min"], facts["max"]) == (int(data.min()), int(data.max()))
    assert facts["nbytes"] == data.nbytes
    assert facts["sha256"] == Volume(data).sha256


def test_info_text_names_every_fact(volvis, npy_volume):
    result = volvis("info", npy_volume)
    assert result.code == 0, result.err
    for label in (
        "format",
        "dims (x, y, z)",
        "22 × 18 × 14",
        "dtype",
        "uint8",
        "spacing",
        "value range",
        "0 .. 250",
        "5,544 bytes",
        "MiB",
        "sha256",
        Volume(blob()).sha256,
    ):
        assert label in result.out


def test_reader_options_reach_a_raw_file(volvis, tmp_path):
    data = np.arange(4 * 3 * 2, dtype="<u2").reshape(2, 3, 4)
    path = tmp_path / "ramp.raw"
    path.write_bytes(data.tobytes())
    result = volvis(
        "info",
        path,
        "--shape",
        "4",
        "3",
        "2",
        "--dtype",
        "uint16",
        "--spacing",
        "1",
        "2",
        "3",
        "--json",
    )
    assert result.code == 0, result.err
    facts = json.loads(result.out)
    assert facts["shape_xyz"] == [4, 3, 2]
    assert facts["spacing_xyz"] == [1.0, 2.0, 3.0]
    assert facts["max"] == 23


def test_a_raw_file_s_header_and_byte_order_are_options(volvis, tmp_path):
    data = (np.arange(4 * 3 * 2).reshape(2, 3, 4) * 100).astype(">u2")
    path = tmp_path / "scanner.raw"
    path.write_bytes(b"HEAD" + data.tobytes())
    dims = ("--shape", "4", "3", "2", "--dtype", "uint16", "--offset", "4", "--json")
    result = volvis("info", path, *dims, "--byte-order", "big")
    assert result.code == 0, result.err
    assert json.loads(result.out)["max"] == 2300
    swapped = json.loads(volvis("info", path, *dims).out)  # little-endian by default
    assert swapped["max"] != 2300


def test_info_on_the_demo_and_a_phantom(volvis):
    result = volvis("info", "--phantom", "sphere", "--phantom-param", "n=12", "--json")
    assert result.code == 0, result.err
    assert json.loads(result.out)["shape_xyz"] == [12, 12, 12]
    result = volvis("info", "--phantom", "cube")
    assert result.code == 2 and "unknown phantom 'cube'" in result.err


@pytest.mark.parametrize(
    ("content", "problem"),
    [
        (b"", "empty"),
        (b"\x00\x01garbage that is no volume", ""),
        (
            b"# AVS field file\nndim=3\ndim1=4\ndim2=4\ndim3=4\nnspace=3\nveclen=1\ndata=byte\n"
            b"field=uniform\n\x0c\x0c" + bytes(10),
            "",
        ),
    ],
)
def test_info_on_a_bad_file_is_one_error_line_with_exit_2(volvis, tmp_path, content, problem):
    path = tmp_path / "bad.fld"
    path.write_bytes(content)
    result = volvis("info", path)
    assert result.code == 2
    assert result.err.startswith(f"volvis: error: {path}")
    assert problem in result.err
    assert result.err.count("\n") == 1 and "Traceback" not in result.err
    assert result.out == ""


def test_info_on_a_missing_file(volvis, tmp_path):
    result = volvis("info", tmp_path / "nope.nrrd")
    assert (
        result.code == 2 and result.err.startswith("volvis: error: ") and "nope.nrrd" in result.err
    )


def test_info_digest_depends_on_the_voxels_not_the_file_format(volvis, tmp_path):
    data = blob()
    np.save(tmp_path / "a.npy", data)
    (tmp_path / "a.raw").write_bytes(data.tobytes())
    from_npy = json.loads(volvis("info", tmp_path / "a.npy", "--json").out)["sha256"]
    raw = volvis(
        "info", tmp_path / "a.raw", "--shape", "22", "18", "14", "--dtype", "uint8", "--json"
    )
    assert json.loads(raw.out)["sha256"] == from_npy
