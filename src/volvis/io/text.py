"""Voxels stored as text (NRRD ``ascii`` encoding, AVS ``filetype=ascii``), parsed in bounded
chunks.

What a text file can hold is checked before anything is allocated: every value but the last
needs at least two bytes (a digit and a separator), so ``count`` values need at least
``2 * count - 1`` bytes. The text is then parsed a chunk at a time straight into an array of
exactly the values wanted; no chunk, and no word in it, grows beyond a fixed size.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

import numpy as np

from volvis.io.common import Progress, check_memory, report
from volvis.io.errors import VolumeReadError

#: Bytes of text read (and line-skipped) per call.
TEXT_CHUNK_BYTES = 2**20
#: The longest word accepted as a number.
MAX_WORD_BYTES = 1024

_SPACES = b" \t\n\r\v\f"


def skip_lines(path: Path, stream: BinaryIO, count: int, what: str) -> None:
    """Move ``stream`` just past its next ``count`` line ends; ``what`` names the setting."""
    left = count
    while left > 0:
        start = stream.tell()
        chunk = stream.read(TEXT_CHUNK_BYTES)
        if not chunk:
            raise VolumeReadError(
                path, f"{what}: the file ends after {count - left:,} of the {count:,} lines"
            )
        found = chunk.count(b"\n")
        if found < left:
            left -= found
            continue
        end = -1
        for _ in range(left):
            end = chunk.find(b"\n", end + 1)
        stream.seek(start + end + 1)
        return


def check_text_size(path: Path, available_bytes: int, count: int, what: str) -> None:
    """Refuse text of ``available_bytes`` that cannot hold ``count`` values (2 bytes each but
    the last)."""
    least = 2 * count - 1
    if available_bytes < least:
        raise VolumeReadError(
            path,
            f"truncated: {what} needs {count:,} values as text, at least {least:,} bytes, but "
            f"the file holds only {max(available_bytes, 0):,}",
        )


def read_text_values(
    path: Path,
    stream: BinaryIO,
    dtype: np.dtype,
    count: int,
    *,
    available_bytes: int,
    what: str,
    offset: int = 0,
    stride: int = 1,
    exact: bool = True,
    progress: Progress = None,
) -> np.ndarray:
    """Parse whitespace-separated numbers from ``stream`` into ``count`` values of ``dtype``.

    Parameters
    ----------
    available_bytes
        Bytes of text left in ``stream`` (checked against ``count`` before allocating).
    what
        Description of the data for messages, e.g. ``"5×3×4 uint8"``.
    offset, stride
        Values skipped first, and the step between the values kept (AVS ``offset``, ``stride``).
    exact
        Whether values after the last one needed are an error (else they are not read).

    Returns
    -------
    numpy.ndarray
        ``count`` values, native byte order.
    """
    dtype = np.dtype(dtype).newbyteorder("=")
    span = offset + (count - 1) * stride + 1  # values the text must hold
    check_text_size(path, available_bytes, span, what)
    check_memory(path, (count,), dtype)
    out = np.empty(count, dtype=dtype)
    seen = done = 0
    for text in _pieces(path, stream):
        values = _parse(path, text, dtype, None if exact else span - seen)
        first = max(offset, seen)
        first += -(first - offset) % stride
        picked = values[first - seen :: stride][: count - done]
        out[done : done + len(picked)] = picked
        seen += len(values)
        done += len(picked)
        report(progress, done / count)
        if seen > span and exact:
            raise VolumeReadError(
                path, f"size mismatch: {what} needs {span:,} values, but the text holds more"
            )
        if done == count and not exact:
            break
    if done < count:
        raise VolumeReadError(
            path, f"truncated: {what} needs {span:,} values, but the text holds only {seen:,}"
        )
    return out


def _pieces(path: Path, stream: BinaryIO) -> Iterator[bytes]:
    """The text in pieces of about :data:`TEXT_CHUNK_BYTES` that end between two words."""
    carry = b""
    while chunk := stream.read(TEXT_CHUNK_BYTES):
        text = carry + chunk
        split = max(text.rfind(space) for space in _SPACES) + 1  # 0: no space at all
        text, carry = text[:split], text[split:]
        if len(carry) > MAX_WORD_BYTES:
            raise VolumeReadError(
                path, f"the text data holds a word of more than {MAX_WORD_BYTES} bytes"
            )
        if text.strip():
            yield text
    if carry.strip():
        yield carry


def _parse(path: Path, text: bytes, dtype: np.dtype, needed: int | None) -> np.ndarray:
    """The numbers in ``text`` as ``dtype``; integers must fit it. With ``needed``, what follows
    the first ``needed`` words is not read (and may be anything)."""
    wide = np.dtype({"i": np.int64, "u": np.uint64}.get(dtype.kind, dtype))
    try:
        values = np.fromstring(text, dtype=wide, sep=" ")
    except ValueError:
        if needed is None:
            raise _not_numbers(path, dtype) from None
        values = _first_words(path, text, wide, needed, dtype)
    if dtype.kind in "iu" and len(values):
        info = np.iinfo(dtype)
        low, high = values.min(), values.max()
        if low < info.min or high > info.max:
            bad = low if low < info.min else high
            raise VolumeReadError(
                path, f"the text data holds {bad}, which does not fit type {dtype.name}"
            )
    return values.astype(dtype, copy=False)


def _first_words(
    path: Path, text: bytes, wide: np.dtype, needed: int, dtype: np.dtype
) -> np.ndarray:
    """The first ``needed`` words of ``text`` as ``wide`` numbers."""
    try:
        return np.array(text.split(None, needed)[:needed]).astype(wide)
    except ValueError:
        raise _not_numbers(path, dtype) from None


def _not_numbers(path: Path, dtype: np.dtype) -> VolumeReadError:
    return VolumeReadError(
        path, f"the text data holds a word that is not a number of type {dtype.name}"
    )
