"""Decompression with a hard cap: streamed, never more output than the header declares.

A compressed volume costs what its header legitimately needs and no more. Before anything is
allocated, the declared size is checked against the memory available now and, for deflate
(gzip, zlib), against what the compressed bytes can hold at all (deflate expands at most about
1032-fold). The data is then inflated chunk by chunk straight into the output array, asking the
decompressor for no more than the bytes still missing; any byte beyond the declared size stops
it at once. Pages of the output that are never written are never touched, so a stream that ends
early costs only what it inflated. No more than ``packed_bytes`` compressed bytes are read.
gzip and bzip2 files may hold several members (streams), as ``cat a.gz b.gz`` makes; they are
inflated one after the other.
"""

from __future__ import annotations

import bz2
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np

from volvis.io.common import Progress, check_memory, format_bytes, report
from volvis.io.errors import VolumeReadError

#: Compressed bytes read per call.
PACKED_CHUNK_BYTES = 2**20
#: Inflated bytes asked for per call (what is skipped included), so no call makes a large
#: temporary.
OUTPUT_CHUNK_BYTES = 16 * 2**20
#: The largest expansion deflate allows (258-byte matches coded in about two bits each).
MAX_DEFLATE_RATIO = 1032
#: Slack for headers and trailers of small streams.
_DEFLATE_SLACK_BYTES = 1024

_GZIP_MAGIC = b"\x1f\x8b"
_BZIP2_MAGIC = b"BZh"


class _ZlibStream:
    """zlib's decompressor with bz2's interface (``needs_input``, input it holds kept inside)."""

    def __init__(self, wbits: int) -> None:
        self._decompressor = zlib.decompressobj(wbits)
        self._tail = b""

    @property
    def needs_input(self) -> bool:
        return not self._tail

    @property
    def eof(self) -> bool:
        return self._decompressor.eof

    @property
    def unused_data(self) -> bytes:
        return self._decompressor.unused_data

    def decompress(self, data: bytes, max_length: int) -> bytes:
        out = self._decompressor.decompress(self._tail + data, max_length)
        self._tail = self._decompressor.unconsumed_tail
        return out


#: codec -> (a new decompressor for one member, the magic that starts a further member).
_CODECS: dict[str, tuple[Callable[[], Any], bytes | None]] = {
    "gzip": (lambda: _ZlibStream(zlib.MAX_WBITS | 16), _GZIP_MAGIC),
    "zlib": (lambda: _ZlibStream(zlib.MAX_WBITS | 32), None),  # a zlib or a gzip header
    "bzip2": (bz2.BZ2Decompressor, _BZIP2_MAGIC),
}
CODECS = tuple(_CODECS)


class InflateOverflowError(VolumeReadError):
    """The compressed data inflates to more than the size the header declares."""


class _Limited:
    """A stream that gives at most ``limit`` more bytes."""

    def __init__(self, stream: BinaryIO, limit: int) -> None:
        self._stream = stream
        self._left = max(limit, 0)

    def read(self, size: int) -> bytes:
        data = self._stream.read(min(size, self._left))
        self._left -= len(data)
        return data


def most_deflated_bytes(packed_bytes: int) -> int:
    """The most bytes ``packed_bytes`` of deflate data (gzip, zlib, PNG) can inflate to."""
    return packed_bytes * MAX_DEFLATE_RATIO + _DEFLATE_SLACK_BYTES


def check_expansion(path: Path, codec: str, packed_bytes: int, needed_bytes: int) -> None:
    """Refuse a declared size that ``packed_bytes`` of deflate data cannot possibly hold."""
    if codec not in ("gzip", "zlib"):
        return
    most = most_deflated_bytes(packed_bytes)
    if needed_bytes > most:
        raise VolumeReadError(
            path,
            f"the header declares {format_bytes(needed_bytes)} of data, but "
            f"{packed_bytes:,} bytes of {codec} data inflate to at most {format_bytes(most)}",
        )


def inflate(
    path: Path,
    stream: BinaryIO,
    codec: str,
    needed_bytes: int,
    *,
    packed_bytes: int,
    skip_bytes: int = 0,
    exact: bool = True,
    progress: Progress = None,
) -> np.ndarray:
    """Inflate ``codec`` data from ``stream`` into exactly ``needed_bytes`` bytes.

    Parameters
    ----------
    path
        The file, for messages.
    stream
        Positioned at the start of the compressed data.
    codec
        One of :data:`CODECS` (``"zlib"`` accepts a zlib or a gzip header).
    needed_bytes
        The size the header declares (after ``skip_bytes``).
    packed_bytes
        Compressed bytes available from ``stream``: no more are read, and the expansion check
        uses them.
    skip_bytes
        Inflated bytes to drop before the data (NRRD ``byte skip``).
    exact
        Whether inflated bytes beyond the declared size (:class:`InflateOverflowError`) and a
        last member cut short are errors (else they are ignored, and inflating stops as soon as
        the data is complete).

    Returns
    -------
    numpy.ndarray
        ``needed_bytes`` uint8 values.
    """
    if codec not in _CODECS:
        raise ValueError(f"unknown codec {codec!r}")
    check_expansion(path, codec, packed_bytes, needed_bytes + skip_bytes)
    check_memory(path, (needed_bytes,), np.uint8)
    out = np.empty(needed_bytes, dtype=np.uint8)
    sink = _Sink(memoryview(out), skip_bytes, exact)
    try:
        ended = _inflate_members(_Limited(stream, packed_bytes), codec, sink, progress)
    except (zlib.error, OSError, EOFError, ValueError) as exc:
        raise VolumeReadError(path, f"the {codec} data is corrupt: {exc}") from None
    if sink.overflow:
        raise InflateOverflowError(
            path,
            f"the {codec} data inflates to more than the {needed_bytes + skip_bytes:,} bytes "
            "the header declares",
        )
    if sink.done < needed_bytes:
        raise VolumeReadError(
            path,
            f"truncated: the header declares {needed_bytes + skip_bytes:,} bytes of data, but "
            f"the {codec} data inflates to only {sink.skipped + sink.done:,}",
        )
    if exact and not ended:
        raise VolumeReadError(
            path, f"truncated: the {codec} data ends before the end of its compressed stream"
        )
    return out


class _Sink:
    """Where inflated bytes go: first ``skip`` dropped, then the output; with ``exact``, a byte
    more is an overflow."""

    def __init__(self, out: memoryview, skip: int, exact: bool) -> None:
        self.out = out
        self.skip = skip
        self.exact = exact
        self.skipped = 0
        self.done = 0
        self.overflow = False

    def wanted(self) -> int:
        """Bytes still missing (plus one to notice an overflow when ``exact``)."""
        return self.skip - self.skipped + len(self.out) - self.done + int(self.exact)

    def take(self, chunk: bytes) -> None:
        drop = min(len(chunk), self.skip - self.skipped)
        self.skipped += drop
        chunk = chunk[drop:]
        room = len(self.out) - self.done
        if len(chunk) > room:
            self.overflow = True
            chunk = chunk[:room]
        self.out[self.done : self.done + len(chunk)] = chunk
        self.done += len(chunk)

    @property
    def finished(self) -> bool:
        """Whether inflating can stop: an overflow, or complete output that may be followed by
        more (not ``exact``)."""
        return self.overflow or (not self.exact and self.done == len(self.out))


def _inflate_members(stream: _Limited, codec: str, sink: _Sink, progress: Progress) -> bool:
    """Inflate member after member until the input ends or the output is complete.

    Returns
    -------
    bool
        Whether the last member inflated reached its end (False when the input is cut short).
    """
    new_decompressor, member_magic = _CODECS[codec]
    decompressor = new_decompressor()
    leftover = b""
    while not sink.finished:
        data = b""
        if decompressor.needs_input:
            data, leftover = leftover or stream.read(PACKED_CHUNK_BYTES), b""
            if not data:
                return False
        sink.take(decompressor.decompress(data, min(sink.wanted(), OUTPUT_CHUNK_BYTES)))
        report(progress, sink.done / max(len(sink.out), 1))
        if decompressor.eof:
            leftover = _next_member(stream, decompressor.unused_data, member_magic)
            if leftover is None:
                return True  # anything after the last member is not data
            decompressor = new_decompressor()
    return decompressor.eof


def _next_member(stream: _Limited, pending: bytes, magic: bytes | None) -> bytes | None:
    """The start of the next member (``pending`` and a few bytes more if it is short), or None
    when what follows is not one."""
    if magic is None:
        return None
    while len(pending) < len(magic):
        more = stream.read(len(magic) - len(pending))
        if not more:
            return None
        pending += more
    return pending if pending.startswith(magic) else None
