"""PNG images that carry their scene: written atomically, read back with it.

The scene is read without decoding the pixels: the file's chunks are walked by their headers
and only the scene's text chunk is read, wherever it lies. Pixels are decoded only up to
:data:`MAX_PNG_PIXELS`, with Pillow's decompression-bomb checks on.
"""

from __future__ import annotations

import io
import os
import struct
import warnings
import zlib
from typing import BinaryIO

import numpy as np
from PIL import Image, PngImagePlugin, UnidentifiedImageError

from volvis.io.inflate import most_deflated_bytes
from volvis.io.scenes import parse_scene, write_atomically
from volvis.model.scene import MAX_SCENE_JSON_BYTES, Scene, register_png_encoder

#: The PNG text chunk keyword under which the scene JSON is stored (an iTXt chunk, UTF-8).
SCENE_KEY = "volvis:scene"
#: The eight bytes every PNG file starts with.
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: The most pixels of an image whose pixels are read: the largest image the render settings
#: allow (16384 × 16384).
MAX_PNG_PIXELS = 16384 * 16384
#: The most bytes of a text chunk: the scene's bound plus room for its keyword and headers.
MAX_TEXT_CHUNK_BYTES = MAX_SCENE_JSON_BYTES + 1024

_TEXT_CHUNKS = (b"tEXt", b"zTXt", b"iTXt")

# volvis checks the pixel count and what the file's bytes can hold itself (see _read_pixels),
# so Pillow's own bomb limit (about 89 M pixels, below images volvis renders) is set to it.
Image.MAX_IMAGE_PIXELS = MAX_PNG_PIXELS


class PngError(ValueError):
    """A PNG that cannot be read, or that carries no volvis scene; the message names the file."""


def encode_png(pixels: np.ndarray, scene: Scene | None = None) -> bytes:
    """PNG bytes of a uint8 ``(H, W, 3|4)`` image, with ``scene`` in a text chunk if given."""
    array = np.asarray(pixels)
    if array.dtype != np.uint8 or array.ndim != 3 or array.shape[2] not in (3, 4):
        raise ValueError(f"expected uint8 (H, W, 3|4) pixels, got {array.dtype} {array.shape}")
    info = PngImagePlugin.PngInfo()
    info.add_text("Software", "volvis")
    if scene is not None:
        info.add_itxt(SCENE_KEY, scene.model_dump_json(), zip=True)
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(array)).save(buffer, format="PNG", pnginfo=info)
    return buffer.getvalue()


register_png_encoder(encode_png)


def write_png(path: str | os.PathLike[str], pixels: np.ndarray, scene: Scene | None = None) -> None:
    """Write a uint8 ``(H, W, 3|4)`` image to ``path`` atomically, with its scene if given."""
    write_atomically(path, encode_png(pixels, scene))


def read_png(path: str | os.PathLike[str]) -> tuple[np.ndarray, str | None]:
    """Pixels ``(H, W, C)`` uint8 and the embedded scene JSON text (None if there is none).

    Raises
    ------
    PngError
        The file is not a readable PNG, a text chunk is larger than :data:`MAX_TEXT_CHUNK_BYTES`,
        or the image has more than :data:`MAX_PNG_PIXELS` pixels (or more than Pillow's
        ``Image.MAX_IMAGE_PIXELS``); refused before the pixels are decoded.
    """
    text = read_png_scene_text(path)
    return _read_pixels(path), text


def read_png_scene_text(path: str | os.PathLike[str]) -> str | None:
    """The scene JSON text embedded in a PNG (None if there is none), without decoding pixels.

    Raises
    ------
    PngError
        The file is not a readable PNG, a text chunk is larger than :data:`MAX_TEXT_CHUNK_BYTES`
        or the scene's text larger than :data:`~volvis.model.scene.MAX_SCENE_JSON_BYTES`.
    """
    try:
        with open(path, "rb") as stream:
            if stream.read(len(PNG_SIGNATURE)) != PNG_SIGNATURE:
                raise PngError(f"{path}: not a readable PNG image (no PNG signature)")
            return _scene_chunk_text(stream, path)
    except OSError as error:
        raise PngError(f"{path}: cannot read image: {error.strerror or error}") from None


def read_png_scene(path: str | os.PathLike[str]) -> Scene:
    """The scene embedded in a PNG that volvis wrote, migrated and validated.

    Raises
    ------
    PngError
        The file is not a readable PNG or carries no volvis scene.
    volvis.io.scenes.SceneFileError
        The embedded scene is not valid (the message names the file and the field).
    """
    text = read_png_scene_text(path)
    if text is None:
        raise PngError(f"{path}: carries no volvis scene (no '{SCENE_KEY}' text chunk)")
    return parse_scene(text, f"{path} (embedded scene)")


def _scene_chunk_text(stream: BinaryIO, path: str | os.PathLike[str]) -> str | None:
    """Walk every chunk after the signature by its header; the scene's text, if any.

    A chunk longer than the rest of the file is refused (Pillow would allocate its declared
    length before reading it), so a file that passes can be decoded at the cost of its pixels.
    """
    file_bytes = os.fstat(stream.fileno()).st_size
    text = None
    while True:
        header = stream.read(8)
        if not header and text is not None:
            return text  # no IEND chunk, but nothing cut off either
        if len(header) < 8:
            raise PngError(f"{path}: not a readable PNG image (it ends before its last chunk)")
        length, kind = struct.unpack(">I4s", header)
        start = stream.tell()
        if kind == b"IEND":
            return text
        if kind in _TEXT_CHUNKS and length > MAX_TEXT_CHUNK_BYTES:
            raise PngError(
                f"{path}: a text chunk of {length:,} bytes, more than the "
                f"{MAX_TEXT_CHUNK_BYTES:,} that volvis reads"
            )
        if length + 4 > file_bytes - start:
            raise PngError(
                f"{path}: not a readable PNG image (a chunk claims {length:,} bytes, more than "
                "the file holds)"
            )
        if kind == b"iTXt" and text is None:
            data = _chunk_data(stream, kind, length, path)
            if data.partition(b"\0")[0] == SCENE_KEY.encode("latin-1"):
                text = _itxt_text(data, path)
        stream.seek(start + length + 4)  # past the data and the CRC


def _chunk_data(stream: BinaryIO, kind: bytes, length: int, path: str | os.PathLike[str]) -> bytes:
    """The data of the chunk whose header was just read, its CRC checked."""
    data, crc = stream.read(length), stream.read(4)
    if len(data) < length or len(crc) < 4:
        raise PngError(f"{path}: not a readable PNG image (a {kind.decode()} chunk is cut off)")
    if zlib.crc32(kind + data) != int.from_bytes(crc, "big"):
        raise PngError(f"{path}: not a readable PNG image (a {kind.decode()} chunk is damaged)")
    return data


def _itxt_text(data: bytes, path: str | os.PathLike[str]) -> str:
    """The text of an iTXt chunk's data, inflated to at most the scene's bound."""
    try:
        _keyword, rest = data.split(b"\0", 1)
        compressed, method, rest = rest[0], rest[1], rest[2:]
        _language, _translated, text = rest.split(b"\0", 2)
        if compressed and method != 0:
            raise ValueError(f"compression method {method}")
        if compressed:
            text = _inflate(text, path)
        return text.decode("utf-8")
    except (ValueError, IndexError, zlib.error) as error:
        raise PngError(f"{path}: its '{SCENE_KEY}' text chunk is malformed ({error})") from None


def _inflate(data: bytes, path: str | os.PathLike[str]) -> bytes:
    """``data`` decompressed, refused past :data:`~volvis.model.scene.MAX_SCENE_JSON_BYTES`."""
    inflater = zlib.decompressobj()
    text = inflater.decompress(data, MAX_SCENE_JSON_BYTES + 1)
    if len(text) > MAX_SCENE_JSON_BYTES:
        raise PngError(
            f"{path}: its scene is more than the {MAX_SCENE_JSON_BYTES:,} bytes a scene may have"
        )
    if not inflater.eof:
        raise ValueError("the compressed text is cut off")
    return text


def _read_pixels(path: str | os.PathLike[str]) -> np.ndarray:
    """The decoded pixels ``(H, W, 3|4)``, refused above :data:`MAX_PNG_PIXELS` before decoding."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path, formats=["PNG"]) as image:
                _check_pixel_count(image, os.path.getsize(path), path)
                image.load()
                return np.asarray(image.convert("RGBA" if "A" in image.mode else "RGB"))
    except PngError:
        raise
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as error:
        raise PngError(f"{path}: refused as a possible decompression bomb: {error}") from None
    except (UnidentifiedImageError, SyntaxError, ValueError) as error:
        raise PngError(f"{path}: not a readable PNG image ({error})") from None
    except OSError as error:
        raise PngError(f"{path}: cannot read image: {error.strerror or error}") from None


def _check_pixel_count(image: Image.Image, file_bytes: int, path: str | os.PathLike[str]) -> None:
    """Refuse, before decoding, more than :data:`MAX_PNG_PIXELS` pixels, or more pixel bytes
    than the file's deflate data can hold (a decompression bomb)."""
    width, height = image.size
    if width * height > MAX_PNG_PIXELS:
        raise PngError(
            f"{path}: the image is {width}×{height} pixels, more than the {MAX_PNG_PIXELS:,} "
            "(16384×16384) that volvis reads"
        )
    bits = 1 if image.mode == "1" else 8 * len(image.getbands())
    pixel_bytes = width * height * bits // 8
    if pixel_bytes > most_deflated_bytes(file_bytes):
        raise PngError(
            f"{path}: refused as a decompression bomb: {width}×{height} pixels cannot be held "
            f"by a {file_bytes:,}-byte file"
        )
