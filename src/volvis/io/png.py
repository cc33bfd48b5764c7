"""PNG images that carry their scene: written atomically, read back with it."""

from __future__ import annotations

import io
import os

import numpy as np
from PIL import Image, PngImagePlugin, UnidentifiedImageError

from volvis.io.scenes import parse_scene, write_atomically
from volvis.model.scene import Scene

#: The PNG text chunk keyword under which the scene JSON is stored (an iTXt chunk, UTF-8).
SCENE_KEY = "volvis:scene"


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


def write_png(path: str | os.PathLike[str], pixels: np.ndarray, scene: Scene | None = None) -> None:
    """Write a uint8 ``(H, W, 3|4)`` image to ``path`` atomically, with its scene if given."""
    write_atomically(path, encode_png(pixels, scene))


def read_png(path: str | os.PathLike[str]) -> tuple[np.ndarray, str | None]:
    """Pixels ``(H, W, C)`` uint8 and the embedded scene JSON text (None if there is none)."""
    try:
        with Image.open(path) as image:
            if image.format != "PNG":
                raise PngError(f"{path}: not a PNG image (it is {image.format})")
            image.load()
            text = image.text.get(SCENE_KEY)
            pixels = np.asarray(image.convert("RGBA" if "A" in image.mode else "RGB"))
    except (UnidentifiedImageError, SyntaxError) as error:
        raise PngError(f"{path}: not a readable PNG image ({error})") from None
    except OSError as error:
        raise PngError(f"{path}: cannot read image: {error.strerror or error}") from None
    return pixels, (None if text is None else str(text))


def read_png_scene(path: str | os.PathLike[str]) -> Scene:
    """The scene embedded in a PNG that volvis wrote, migrated and validated.

    Raises
    ------
    PngError
        The file is not a readable PNG or carries no volvis scene.
    volvis.io.scenes.SceneFileError
        The embedded scene is not valid (the message names the file and the field).
    """
    _, text = read_png(path)
    if text is None:
        raise PngError(f"{path}: carries no volvis scene (no '{SCENE_KEY}' text chunk)")
    return parse_scene(text, f"{path} (embedded scene)")
