"""The table of formats: which reader handles a path, by magic bytes, suffix or folder contents."""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from volvis.io.common import Decoded, read_start
from volvis.io.errors import VolumeReadError

#: Bytes of a file's start handed to the magic tests (decompressed first when gzip).
HEAD_BYTES = 1024

_GZIP_MAGIC = b"\x1f\x8b"


class FormatInfo(NamedTuple):
    """A supported format as shown to users (file dialogs, ``--help``)."""

    name: str
    suffixes: tuple[str, ...]
    description: str


@dataclass(frozen=True)
class Format:
    """One reader and how to recognise its files.

    Attributes
    ----------
    key
        Short name accepted by ``read_volume(..., format=key)``.
    name
        Name stored as ``metadata["format"]``.
    suffixes
        Lower-case file name endings, with the dot (``".nii.gz"``).
    description
        One line for users.
    read
        ``read(path, progress, **options) -> Decoded``.
    options
        Names of the keyword options ``read`` accepts.
    magic
        Test on the file's first bytes; None where the format has no magic.
    claims_folder
        Test whether a folder holds this format; None where folders are not read.
    """

    key: str
    name: str
    suffixes: tuple[str, ...]
    description: str
    read: Callable[..., Decoded]
    options: tuple[str, ...] = ()
    magic: Callable[[bytes], bool] | None = None
    claims_folder: Callable[[Path], bool] | None = None

    @property
    def info(self) -> FormatInfo:
        """The user-facing description."""
        return FormatInfo(self.name, self.suffixes, self.description)


_FORMATS: list[Format] = []


def register(fmt: Format) -> None:
    """Add a format; magic and folder tests run in registration order."""
    if any(f.key == fmt.key for f in _FORMATS):
        raise ValueError(f"format {fmt.key!r} is already registered")
    _FORMATS.append(fmt)


def formats() -> tuple[Format, ...]:
    """Every registered format, in registration order."""
    return tuple(_FORMATS)


def by_name(path: Path, name: str) -> Format:
    """The format called ``name`` (its key, its name or one of its suffixes, any case)."""
    wanted = name.strip().lower().lstrip(".")
    for fmt in _FORMATS:
        names = {fmt.key, fmt.name.lower(), *(s.lstrip(".") for s in fmt.suffixes)}
        if wanted in names:
            return fmt
    known = ", ".join(f.key for f in _FORMATS)
    raise VolumeReadError(path, f"unknown format {name!r}; known formats: {known}")


def detect(path: Path) -> Format:
    """The format of ``path``: a folder by its contents, a file by magic, then by suffix."""
    if path.is_dir():
        return _detect_folder(path)
    head = read_head(path)
    for fmt in _FORMATS:
        if fmt.magic is not None and fmt.magic(head):
            return fmt
    by_suffix = _by_suffix(path)
    if by_suffix is None:
        known = ", ".join(s for f in _FORMATS for s in f.suffixes)
        raise VolumeReadError(
            path, f"unknown file type (no known magic bytes or suffix; known suffixes: {known})"
        )
    return by_suffix


def read_head(path: Path) -> bytes:
    """The first :data:`HEAD_BYTES` of a file, decompressed when it is gzip."""
    head = read_start(path, HEAD_BYTES, empty_ok=True)
    if head.startswith(_GZIP_MAGIC):
        try:
            return zlib.decompressobj(zlib.MAX_WBITS | 16).decompress(head, HEAD_BYTES)
        except zlib.error:
            return head
    return head


def _by_suffix(path: Path) -> Format | None:
    lower = path.name.lower()
    matches = [(len(s), f) for f in _FORMATS for s in f.suffixes if lower.endswith(s)]
    return max(matches, key=lambda m: m[0])[1] if matches else None


def _detect_folder(path: Path) -> Format:
    """The format that claims the folder, else the folder format its name's suffix names
    (``x.ome.zarr``: its reader says what is wrong with it)."""
    for fmt in _FORMATS:
        if fmt.claims_folder is not None and fmt.claims_folder(path):
            return fmt
    by_suffix = _by_suffix(path)
    if by_suffix is not None and by_suffix.claims_folder is not None:
        return by_suffix
    readers = " or ".join(f.name for f in _FORMATS if f.claims_folder is not None)
    raise VolumeReadError(path, f"the folder holds no files of a known kind ({readers})")


def check_options(path: Path, fmt: Format, options: dict[str, Any]) -> None:
    """Refuse keyword options the format's reader does not take."""
    unknown = sorted(set(options) - set(fmt.options))
    if unknown:
        takes = ", ".join(fmt.options) or "no options"
        raise VolumeReadError(
            path, f"option(s) {', '.join(unknown)} do not apply to {fmt.name} (it takes: {takes})"
        )
