"""OME-Zarr reader: NGFF 0.4 (zarr v2) and 0.5 (zarr v3) pyramids, the level the memory budget
picks, axes, units and transformations, and one clear error for each malformed store."""

from __future__ import annotations

import json
import shutil
import warnings

import numcodecs
import numpy as np
import pytest
import zarr
from tests.io.ngff_stores import multiscale_of, pyramid, set_multiscale, write_ngff
from zarr.codecs import BloscCodec, BytesCodec, GzipCodec, ZstdCodec

from volvis.io import VolumeReadError, VolumeReadWarning, read_volume
from volvis.io.omezarr import LEVEL_KEY, LEVELS_KEY
from volvis.io.references import open_reference
from volvis.io.sources import open_source
from volvis.model.memory import (
    MEMORY_BUDGET_BYTES,
    MEMORY_BUDGET_ENV,
    SizeError,
    memory_budget_bytes,
    parse_size,
)
from volvis.model.volume import READER_OPTIONS

#: A non-constant volume of 12×10×8 voxels (x, y, z).
VOXELS = (np.arange(8 * 10 * 12) % 251).reshape(8, 10, 12).astype("<u2")
SCALE = (2.0, 0.5, 0.25)  # z, y, x
TRANSLATION = (10.0, -4.0, 1.5)
#: Codecs of each NGFF version: zarr v3 codecs for 0.5, numcodecs for 0.4.
CODECS = {
    "0.5": {"gzip": [GzipCodec()], "blosc": [BloscCodec()], "zstd": [ZstdCodec()], "none": None},
    "0.4": {
        "gzip": numcodecs.GZip(),
        "blosc": numcodecs.Blosc(),
        "zstd": numcodecs.Zstd(),
        "none": None,
    },
}


@pytest.fixture
def budget():
    """Set the memory budget for the test: ``budget(bytes)``."""
    tokens = []

    def set_budget(size: int | None) -> None:
        tokens.append(MEMORY_BUDGET_BYTES.set(size))

    yield set_budget
    for token in reversed(tokens):
        MEMORY_BUDGET_BYTES.reset(token)


def store(tmp_path, data=VOXELS, name="image.ome.zarr", **options):
    """A 3-level store of ``data`` with the anisotropic scale and translation above."""
    options = {"scale": SCALE, "translation": TRANSLATION, **options}
    return write_ngff(tmp_path / name, data, **options)


def level_bytes(level: int) -> int:
    return pyramid(VOXELS, "zyx", level + 1)[level].nbytes


# --- what is read ---------------------------------------------------------------------------


@pytest.mark.parametrize("codec", ["gzip", "blosc", "zstd", "none"])
@pytest.mark.parametrize("ngff", ["0.4", "0.5"])
def test_every_level_reads_back_with_its_geometry(tmp_path, ngff, codec):
    path = store(tmp_path, ngff=ngff, compressor=CODECS[ngff][codec])
    for level, expected in enumerate(pyramid(VOXELS, "zyx", 3)):
        volume = read_volume(path, level=level)
        np.testing.assert_array_equal(volume.data, expected)
        factor = 2.0**level
        assert volume.spacing == pytest.approx([s * factor for s in SCALE[::-1]])
        assert volume.origin == pytest.approx(TRANSLATION[::-1])
        assert volume.length_unit == "µm"
        assert volume.metadata["format"] == "OME-Zarr"
        assert volume.metadata["ome_zarr_version"] == ngff
        assert volume.metadata[LEVEL_KEY] == level


def test_the_levels_are_listed_finest_first(tmp_path):
    levels = read_volume(store(tmp_path)).metadata[LEVELS_KEY]
    assert [level["shape_xyz"] for level in levels] == [[12, 10, 8], [6, 5, 4], [3, 3, 2]]
    assert [level["nbytes"] for level in levels] == [level_bytes(n) for n in range(3)]
    assert levels[1]["spacing_xyz"] == [0.5, 1.0, 4.0]
    assert [level["path"] for level in levels] == ["0", "1", "2"]


@pytest.mark.parametrize("ngff", ["0.4", "0.5"])
def test_time_and_channel_pick_one_volume_of_tczyx(tmp_path, ngff):
    data = np.stack([np.stack([VOXELS + 3 * t + c for c in range(2)]) for t in range(3)])
    path = store(tmp_path, data, ngff=ngff, axes="tczyx", scale=(1, 1, *SCALE), translation=None)
    volume = read_volume(path, time=2, channel=1)
    np.testing.assert_array_equal(volume.data, VOXELS + 7)
    assert volume.spacing == pytest.approx(SCALE[::-1])
    assert (volume.metadata["ome_zarr_time"], volume.metadata["ome_zarr_channel"]) == (2, 1)
    np.testing.assert_array_equal(read_volume(path).data, VOXELS)  # t = 0, c = 0
    with pytest.raises(VolumeReadError, match="option channel=2: the axis 'c' has 2 entries"):
        read_volume(path, channel=2)


def test_axes_in_another_order_are_transposed(tmp_path):
    path = store(tmp_path, np.ascontiguousarray(VOXELS.transpose(2, 1, 0)), levels=1)
    multiscale = multiscale_of(path)
    multiscale["axes"] = [{"name": n, "type": "space", "unit": "micrometer"} for n in "xyz"]
    set_multiscale(path, multiscale)
    volume = read_volume(path)
    np.testing.assert_array_equal(volume.data, VOXELS)
    assert volume.spacing == pytest.approx(SCALE)  # the scale lists x, y, z now


def test_a_2d_image_is_one_slice(tmp_path):
    volume = read_volume(store(tmp_path, VOXELS[3], axes="yx", scale=(0.5, 0.25), translation=None))
    assert volume.shape_xyz == (12, 10, 1)
    np.testing.assert_array_equal(volume.data[0], VOXELS[3])


def test_units_of_the_space_axes_are_brought_to_the_x_axis_unit(tmp_path):
    path = store(tmp_path, levels=1)
    multiscale = multiscale_of(path)
    multiscale["axes"][0]["unit"] = "millimeter"  # z
    set_multiscale(path, multiscale)
    volume = read_volume(path)
    assert volume.spacing == (0.25, 0.5, 2000.0)
    assert volume.origin == (1.5, -4.0, 10000.0)
    assert volume.length_unit == "µm"


def test_an_unknown_unit_leaves_the_spacing_unitless_with_a_warning(tmp_path):
    path = store(tmp_path, levels=1, unit="furlong")
    with pytest.warns(VolumeReadWarning, match="unknown length unit 'furlong'"):
        volume = read_volume(path)
    assert volume.length_unit == "units"


def test_the_multiscale_wide_scale_follows_each_level(tmp_path):
    path = store(tmp_path, overall_scale=(3.0, 3.0, 3.0))
    volume = read_volume(path, level=1)
    assert volume.spacing == pytest.approx([6 * s for s in SCALE[::-1]])
    assert volume.origin == pytest.approx([3 * t for t in TRANSLATION[::-1]])


def test_a_sharded_array_reads_back(tmp_path):
    path = tmp_path / "sharded.ome.zarr"
    group = zarr.open_group(path, mode="w", zarr_format=3)
    array = group.create_array(
        "0", shape=VOXELS.shape, dtype=VOXELS.dtype, chunks=(2, 5, 6), shards=(4, 10, 12)
    )
    array[...] = VOXELS
    set_multiscale(path, _one_level_multiscale())
    np.testing.assert_array_equal(read_volume(path).data, VOXELS)


@pytest.mark.parametrize("ngff", ["0.4", "0.5"])
def test_big_endian_voxels_read_back_in_native_order(tmp_path, ngff):
    path = tmp_path / "big.ome.zarr"
    group = zarr.open_group(path, mode="w", zarr_format=3 if ngff == "0.5" else 2)
    if ngff == "0.5":
        array = group.create_array(
            "0", shape=VOXELS.shape, dtype="uint16", serializer=BytesCodec(endian="big")
        )
    else:
        array = group.create_array("0", shape=VOXELS.shape, dtype=">u2")
    array[...] = VOXELS
    set_multiscale(path, _one_level_multiscale(), ngff)
    volume = read_volume(path)
    np.testing.assert_array_equal(volume.data, VOXELS)
    assert volume.data.dtype.isnative


def _one_level_multiscale():
    scale = [{"type": "scale", "scale": [1, 1, 1]}]
    return {
        "axes": [{"name": n, "type": "space"} for n in "zyx"],
        "datasets": [{"path": "0", "coordinateTransformations": scale}],
    }


def test_progress_is_reported_per_slab_of_rows_of_chunks(tmp_path, monkeypatch):
    fractions = []
    monkeypatch.setattr("volvis.io.omezarr.SLAB_BYTES", 960)  # two rows of 2 × 10 × 12 uint16
    read_volume(store(tmp_path, chunks=(2, 10, 12)), progress=fractions.append)
    assert fractions[:2] == [0.5, 1.0]


def test_a_missing_chunk_holds_the_fill_value(tmp_path):
    path = store(tmp_path, levels=1, chunks=(4, 10, 12))
    (path / "0" / "c" / "1" / "0" / "0").unlink()  # zarr writes no chunk of fill values
    volume = read_volume(path)
    np.testing.assert_array_equal(volume.data[:4], VOXELS[:4])
    assert not volume.data[4:].any()


def test_the_folder_is_recognised_by_its_metadata_whatever_its_name(tmp_path):
    path = store(tmp_path, name="plain-name")
    assert read_volume(path).metadata["format"] == "OME-Zarr"
    assert read_volume(path, format="omezarr").metadata["format"] == "OME-Zarr"


# --- the memory budget --------------------------------------------------------------------


def test_a_level_larger_than_the_budget_opens_an_overview_beside_its_pyramid(tmp_path, budget):
    path = store(tmp_path)
    budget(level_bytes(1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        volume = read_volume(path)
    assert volume.shape_xyz == (3, 3, 2)  # the finest within a quarter of the budget
    assert volume.pyramid_level == volume.metadata[LEVEL_KEY] == 2
    reason = volume.metadata["ome_zarr_level_reason"]
    assert "level 0 is larger than the memory budget of 240 B" in reason
    pyramid = volume.pyramid
    assert [level.shape_zyx for level in pyramid.levels] == [(8, 10, 12), (4, 5, 6), (2, 3, 3)]
    assert pyramid.level_policy is None
    assert pyramid.value_range == (float(volume.data.min()), float(volume.data.max()))  # no omero
    assert np.array_equal(pyramid.region(0, (1, 2, 3), (5, 7, 9)), VOXELS[1:5, 2:7, 3:9])


def test_the_overview_is_the_finest_level_within_a_quarter_of_the_budget(tmp_path, budget):
    budget(level_bytes(0) - 1)
    assert read_volume(store(tmp_path)).pyramid_level == 1


def test_the_finest_level_within_the_budget_opens_without_a_warning(tmp_path, budget):
    budget(level_bytes(0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert read_volume(store(tmp_path)).metadata[LEVEL_KEY] == 0


def test_a_level_asked_for_beyond_the_budget_is_read_in_bricks(tmp_path, budget):
    budget(1)
    volume = read_volume(store(tmp_path), level=0)
    assert volume.shape_xyz == (3, 3, 2)
    assert volume.pyramid.level_policy == 0
    assert volume.metadata[READER_OPTIONS] == {"level": 0, "overview": 2}


def test_a_level_asked_for_within_the_budget_is_read_whole(tmp_path, budget):
    budget(level_bytes(0))
    volume = read_volume(store(tmp_path), level=0)
    assert volume.shape_xyz == (12, 10, 8)
    assert volume.metadata["ome_zarr_level_reason"] == "level=0 was asked for"


def test_a_level_asked_for_that_exceeds_the_memory_free_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr("volvis.io.common.usable_memory_bytes", lambda: level_bytes(1))
    path = store(tmp_path)
    with pytest.raises(VolumeReadError, match="more than the 240 B of memory free for it now"):
        read_volume(path, level=0)
    assert read_volume(path, level=1).shape_xyz == (6, 5, 4)


def test_the_environment_sets_the_budget(tmp_path, monkeypatch):
    monkeypatch.setenv(MEMORY_BUDGET_ENV, "300B")
    assert memory_budget_bytes() == 300
    assert (
        "memory budget of 300 B" in read_volume(store(tmp_path)).metadata["ome_zarr_level_reason"]
    )
    monkeypatch.setenv(MEMORY_BUDGET_ENV, "lots")
    with pytest.raises(VolumeReadError, match=f"{MEMORY_BUDGET_ENV}: 'lots' is not a size"):
        read_volume(tmp_path / "image.ome.zarr")


def test_the_budget_defaults_to_half_the_physical_memory(monkeypatch):
    monkeypatch.delenv(MEMORY_BUDGET_ENV, raising=False)
    monkeypatch.setattr("volvis.model.memory.physical_memory_bytes", lambda: 8 * 2**30)
    assert memory_budget_bytes() == 4 * 2**30


@pytest.mark.parametrize(
    ("text", "size"),
    [
        ("4GiB", 4 * 2**30),
        ("512MiB", 512 * 2**20),
        ("512MB", 512 * 10**6),
        ("2e9", 2 * 10**9),
        (" 1.5 gib ", 3 * 2**29),
        ("100", 100),
        ("10kB", 10_000),
    ],
)
def test_sizes_parse(text, size):
    assert parse_size(text) == size


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        ("", "is not a size"),
        ("lots", "is not a size"),
        ("-1GiB", "is not a size"),
        ("4 GiBs", "unknown unit 'GiBs'"),
        ("0", "from 1 byte to 1 EiB"),
        ("1e999", "from 1 byte to 1 EiB"),
        ("9" * 500, "from 1 byte to 1 EiB"),
    ],
)
def test_bad_sizes_are_one_clear_error(text, problem):
    with pytest.raises(SizeError, match=problem):
        parse_size(text)


def test_a_percentage_is_of_the_physical_memory(monkeypatch):
    monkeypatch.setattr("volvis.model.memory.physical_memory_bytes", lambda: 1000)
    assert parse_size("25%") == 250


# --- scenes ----------------------------------------------------------------------------------


def test_a_scene_keeps_the_level_the_budget_chose_and_opens_it_again(tmp_path, budget):
    path = store(tmp_path)
    budget(level_bytes(0))
    source = open_source(path, options={"level": 1})
    reference = source.reference
    assert reference.options == {"level": 1}
    budget(None)
    again = open_reference(reference, tmp_path / "scene.json")
    assert again.sha256 == reference.sha256
    assert again.metadata[LEVEL_KEY] == 1


def test_a_scene_of_bricks_keeps_its_overview_and_opens_it_again(tmp_path, budget):
    path = store(tmp_path)
    budget(level_bytes(1))
    reference = open_source(path).reference
    assert reference.options == {"level": "auto", "overview": 2}
    budget(None)  # another machine: the default budget would hold level 0 whole
    again = open_reference(reference, tmp_path / "scene.json")
    assert again.sha256 == reference.sha256
    assert again.pyramid_level == 2 and again.pyramid.level_policy is None


# --- malformed stores ---------------------------------------------------------------------


def _edit_multiscale(edit):
    def apply(path):
        multiscale = multiscale_of(path)
        edit(multiscale)
        set_multiscale(path, multiscale)

    return apply


def _edit_json(name, edit):
    def apply(path):
        file = path / name
        document = json.loads(file.read_text())
        edit(document)
        file.write_text(json.dumps(document))

    return apply


def _set(key, value):
    return lambda document: document.__setitem__(key, value)


def _dataset(number, key, value):
    return _edit_multiscale(lambda m: m["datasets"][number].__setitem__(key, value))


def _scale(value):
    return _edit_multiscale(
        lambda m: m["datasets"][0]["coordinateTransformations"][0].__setitem__("scale", value)
    )


MALFORMED = {
    "not an ome group": (
        _edit_json("zarr.json", _set("attributes", {})),
        "not an OME-Zarr image \\(no 'ome' key\\)",
    ),
    "no multiscales": (
        _edit_json("zarr.json", _set("attributes", {"ome": {"version": "0.5"}})),
        "no 'multiscales' list",
    ),
    "another version": (
        _edit_json("zarr.json", lambda d: d["attributes"]["ome"].__setitem__("version", "0.4")),
        "OME-Zarr version '0.4' on zarr v3",
    ),
    "axes a string": (_edit_multiscale(_set("axes", "zyx")), "axes must list 2 to 5 axes"),
    "axis without a name": (
        _edit_multiscale(lambda m: m["axes"][0].pop("name")),
        r"axes\[0\] needs a 'name'",
    ),
    "repeated axis": (
        _edit_multiscale(lambda m: m["axes"][0].__setitem__("name", "y")),
        "repeat a name",
    ),
    "space axis q": (
        _edit_multiscale(lambda m: m["axes"][2].__setitem__("name", "q")),
        r"space axes must be x, y and z \(or x and y\), not \['q', 'y', 'z'\]",
    ),
    "fewer axes than dims": (
        _edit_multiscale(lambda m: m["axes"].pop(0)),
        r"scale must be a list of 2 numbers",
    ),
    "no datasets": (_edit_multiscale(_set("datasets", [])), "must list 1 to 64 pyramid levels"),
    "65 levels": (
        _edit_multiscale(lambda m: m.__setitem__("datasets", m["datasets"] * 22)),
        "must list 1 to 64 pyramid levels",
    ),
    "path up": (_dataset(1, "path", "../image.ome.zarr/0"), "leaves the image group's folder"),
    "path absolute": (_dataset(1, "path", "/etc"), "'/etc' is not a path inside the group"),
    "path inner dots": (_dataset(1, "path", "1/../0"), "leaves the image group's folder"),
    "path missing": (_dataset(1, "path", None), r"datasets\[1\] needs a 'path'"),
    "array missing": (_dataset(1, "path", "7"), r"the array '7' of .*datasets\[1\] is missing"),
    "path a group": (_dataset(1, "path", "."), "leaves the image group's folder"),
    "scale zero": (_scale([0, 1, 1]), r"scale \[0.0, 1.0, 1.0\] must be positive"),
    "scale negative": (_scale([1, -0.5, 1]), "must be positive"),
    "scale short": (_scale([1, 1]), "scale must be a list of 3 numbers"),
    "scale not numbers": (_scale([True, "1", 1]), "scale must be a list of 3 numbers"),
    "scale overflows": (
        _edit_multiscale(
            lambda m: m.__setitem__(
                "coordinateTransformations", [{"type": "scale", "scale": [1e308] * 3}]
            )
        ),
        r"voxel spacing \(2.5e\+307, 5e\+307, inf\) is not three positive numbers",
    ),
    "no scale": (
        _dataset(0, "coordinateTransformations", [{"type": "translation", "translation": [0] * 3}]),
        r"must be a scale and optionally a translation, not \['translation'\]",
    ),
    "scale in a file": (
        _dataset(0, "coordinateTransformations", [{"type": "scale", "path": "scale.bin"}]),
        "scale must be a list of 3 numbers",
    ),
    "translation not finite": (
        _edit_multiscale(
            lambda m: m["datasets"][0]["coordinateTransformations"][1].__setitem__(
                "translation", [1, 2, 1e999]
            )
        ),
        "not finite",
    ),
    "levels in the wrong order": (
        _edit_multiscale(lambda m: m["datasets"].reverse()),
        "levels must go from the finest to the coarsest",
    ),
    "mismatched dims": (
        _edit_json("1/zarr.json", _set("shape", [4, 5])),
        "cannot open the array '1'",
    ),
    "negative shape": (_edit_json("0/zarr.json", _set("shape", [-8, 10, 12])), "non-negative"),
    "strings": (
        _edit_json("0/zarr.json", _set("data_type", "string")),
        "cannot open the array '0'|holds .*, not real numbers",
    ),
    "not json": (lambda path: (path / "zarr.json").write_text("{nope"), "cannot open the zarr"),
    "an array, not a group": (
        lambda path: shutil.copy(path / "0" / "zarr.json", path / "zarr.json"),
        "the folder is a zarr array; an OME-Zarr image is a group of arrays",
    ),
}


@pytest.mark.parametrize("case", MALFORMED)
def test_a_malformed_store_is_one_clear_error(tmp_path, case):
    edit, problem = MALFORMED[case]
    path = store(tmp_path)
    edit(path)
    with pytest.raises(VolumeReadError, match=problem) as caught:
        read_volume(path)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize(
    ("options", "problem"),
    [
        ({"level": 3}, r"option level=3: the image has 3 level\(s\), 0 to 2"),
        ({"level": -1}, "option level=-1 must be a whole number ≥ 0"),
        ({"level": "1"}, "option level='1' must be a whole number"),
        ({"level": True}, "option level=True must be a whole number"),
        ({"time": 1}, "option time=1: the image has no time axis"),
        ({"channel": 1.5}, "option channel=1.5 must be a whole number"),
        ({"index": 0}, r"do not apply to OME-Zarr \(it takes: level, time, channel, overview\)"),
    ],
)
def test_bad_options_are_one_clear_error(tmp_path, options, problem):
    with pytest.raises(VolumeReadError, match=problem):
        read_volume(store(tmp_path), **options)


def test_a_folder_named_zarr_without_a_group_says_so(tmp_path):
    (tmp_path / "empty.ome.zarr").mkdir()
    with pytest.raises(VolumeReadError, match="holds no zarr group"):
        read_volume(tmp_path / "empty.ome.zarr")


def test_a_file_named_zarr_is_not_an_image(tmp_path):
    path = tmp_path / "file.ome.zarr"
    path.write_text("{}")
    with pytest.raises(VolumeReadError, match="an OME-Zarr image is a folder"):
        read_volume(path)


def test_a_bioformats2raw_collection_points_to_its_images(tmp_path):
    path = tmp_path / "collection.zarr"
    zarr.open_group(path, mode="w", zarr_format=2).attrs["bioformats2raw.layout"] = 3
    with pytest.raises(VolumeReadError, match=r"bioformats2raw collection: .*collection.zarr/0"):
        read_volume(path)


def test_a_level_cut_into_too_many_tiny_chunks_is_one_clear_error(tmp_path):
    data = np.zeros((4096, 2, 2), np.uint8)
    path = write_ngff(tmp_path / "fine.ome.zarr", data, chunks=(1, 2, 2), levels=1)
    with pytest.raises(VolumeReadError, match="4,096 chunks of 4 B, too fine to read in time"):
        read_volume(path)
