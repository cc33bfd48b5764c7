"""The scene chunk of a volvis PNG read by bounded means, and hostile PNGs refused as PngError."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from PIL import Image, ImageFile, PngImagePlugin

from volvis.io.png import (
    MAX_PNG_PIXELS,
    PNG_SIGNATURE,
    SCENE_KEY,
    PngError,
    encode_png,
    read_png,
    read_png_scene,
)
from volvis.model.scene import MAX_SCENE_JSON_BYTES, Scene, VolumeReference


@pytest.fixture
def scene() -> Scene:
    return Scene(volume=VolumeReference(demo=True, sha256="ab" * 32))


def _chunks(png: bytes) -> list[tuple[bytes, bytes]]:
    """``(kind, data)`` of each chunk of ``png``."""
    chunks, at = [], len(PNG_SIGNATURE)
    while at < len(png):
        length, kind = struct.unpack(">I4s", png[at : at + 8])
        chunks.append((kind, png[at + 8 : at + 8 + length]))
        at += 12 + length
    return chunks


def _png(chunks: list[tuple[bytes, bytes]]) -> bytes:
    """A PNG file of ``(kind, data)`` chunks, each with its length and CRC."""
    parts = [PNG_SIGNATURE]
    for kind, data in chunks:
        crc = zlib.crc32(kind + data)
        parts.append(struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc))
    return b"".join(parts)


def _itxt(text: bytes, *, compressed: bool = True) -> tuple[bytes, bytes]:
    body = zlib.compress(text) if compressed else text
    return b"iTXt", SCENE_KEY.encode() + b"\0" + bytes([compressed, 0]) + b"\0\0" + body


def _declared(width: int, height: int, scene: Scene) -> bytes:
    """A grey PNG that declares ``width`` × ``height`` pixels and holds only a few bytes."""
    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return _png(
        [
            (b"IHDR", header),
            _itxt(scene.model_dump_json().encode()),
            (b"IDAT", zlib.compress(b"\0" * 64)),
            (b"IEND", b""),
        ]
    )


def _pixels() -> np.ndarray:
    return np.arange(5 * 7 * 3, dtype=np.uint8).reshape(5, 7, 3)


def test_the_scene_is_read_without_decoding_the_pixels(tmp_path, scene, monkeypatch):
    path = tmp_path / "img.png"
    png = encode_png(_pixels(), scene)
    kinds = [kind for kind, _ in _chunks(png)]
    assert kinds.index(b"iTXt") < kinds.index(b"IDAT"), "volvis writes the scene first"
    path.write_bytes(png)

    def no_decoding(*_args, **_kwargs):
        raise AssertionError("the pixels were decoded")

    monkeypatch.setattr(ImageFile.ImageFile, "load", no_decoding)
    monkeypatch.setattr(Image, "open", no_decoding)
    assert read_png_scene(path) == scene


def test_a_scene_chunk_after_the_pixel_data_is_found(tmp_path, scene):
    chunks = _chunks(encode_png(_pixels(), scene))
    scene_chunk = next(chunk for chunk in chunks if chunk[0] == b"iTXt")
    chunks.remove(scene_chunk)
    chunks.insert(len(chunks) - 1, scene_chunk)  # just before IEND
    path = tmp_path / "late.png"
    path.write_bytes(_png(chunks))
    assert [kind for kind, _ in _chunks(path.read_bytes())][-2:] == [b"iTXt", b"IEND"]
    assert read_png_scene(path) == scene
    pixels, text = read_png(path)
    np.testing.assert_array_equal(pixels, _pixels())
    assert Scene.from_json(text) == scene


def test_an_uncompressed_scene_chunk_is_read(tmp_path, scene):
    chunks = [c for c in _chunks(encode_png(_pixels())) if c[0] != b"IEND"]
    path = tmp_path / "plain.png"
    path.write_bytes(_png([*chunks, _itxt(scene.model_dump_json().encode(), compressed=False)]))
    assert read_png_scene(path) == scene


def test_an_oversize_text_chunk_is_refused(tmp_path):
    info = PngImagePlugin.PngInfo()
    info.add_text("Comment", "x" * (2 * MAX_SCENE_JSON_BYTES))
    path = tmp_path / "big-text.png"
    Image.fromarray(_pixels()).save(path, pnginfo=info)
    with pytest.raises(PngError, match=rf"^{path}: a text chunk of 2,097,1\d\d bytes, more than"):
        read_png_scene(path)
    with pytest.raises(PngError, match="a text chunk of"):
        read_png(path)


def test_a_text_chunk_is_refused_by_its_length_before_it_is_read(tmp_path):
    header = (b"IHDR", struct.pack(">IIBBBBB", 1, 1, 8, 0, 0, 0, 0))
    lying = struct.pack(">I", 2**31 - 1) + b"iTXt" + SCENE_KEY.encode() + b"\0"  # then EOF
    path = tmp_path / "lying.png"
    path.write_bytes(_png([header]) + lying)
    with pytest.raises(PngError, match="a text chunk of 2,147,483,647 bytes"):
        read_png_scene(path)


def test_a_scene_that_inflates_past_the_bound_is_refused(tmp_path):
    chunks = [c for c in _chunks(encode_png(_pixels())) if c[0] != b"IEND"]
    bomb = _itxt(b" " * (16 * MAX_SCENE_JSON_BYTES))
    assert len(bomb[1]) < MAX_SCENE_JSON_BYTES // 64, "a small chunk"
    path = tmp_path / "bomb.png"
    path.write_bytes(_png([*chunks, bomb, (b"IEND", b"")]))
    with pytest.raises(PngError, match=f"more than the {MAX_SCENE_JSON_BYTES:,} bytes"):
        read_png_scene(path)


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (lambda png: png[: len(png) // 2], "not a readable PNG image"),
        (lambda png: png.replace(b"volvis:scene", b"volvis:scenf", 1), "iTXt chunk is damaged"),
        (lambda png: b"GIF89a" + png[6:], "no PNG signature"),
    ],
)
def test_a_damaged_png_is_one_png_error(tmp_path, scene, damage, message):
    path = tmp_path / "bad.png"
    path.write_bytes(damage(encode_png(_pixels(), scene)))
    with pytest.raises(PngError, match=message):
        read_png_scene(path)


def test_a_decompression_bomb_is_refused_before_decoding(tmp_path, scene):
    path = tmp_path / "bomb.png"
    path.write_bytes(_declared(40000, 40000, scene))
    assert read_png_scene(path) == scene, "the scene alone reads"
    with pytest.raises(PngError, match="decompression bomb"):
        read_png(path)


def test_pillows_decompression_bomb_warning_is_a_png_error(tmp_path, scene, monkeypatch):
    path = tmp_path / "img.png"
    path.write_bytes(encode_png(np.zeros((12, 12, 3), dtype=np.uint8), scene))
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 100)  # 144 pixels: a warning, not an error
    with pytest.raises(PngError, match=rf"^{path}: refused as a possible decompression bomb"):
        read_png(path)


def test_the_pixel_bound_holds_without_pillows_check(tmp_path, scene, monkeypatch):
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", None)
    path = tmp_path / "huge.png"
    path.write_bytes(_declared(16385, 16384, scene))
    assert MAX_PNG_PIXELS < 16385 * 16384
    with pytest.raises(PngError, match="16385×16384 pixels, more than the 268,435,456"):
        read_png(path)


def test_pixels_the_file_cannot_hold_are_refused_before_decoding(tmp_path, scene):
    path = tmp_path / "bomb.png"
    path.write_bytes(_declared(16000, 16000, scene))  # within the bound, a few hundred bytes
    with pytest.raises(PngError, match="cannot be held by a"):
        read_png(path)


def test_the_largest_image_volvis_renders_is_not_refused_by_pillows_limit():
    assert Image.MAX_IMAGE_PIXELS >= MAX_PNG_PIXELS
