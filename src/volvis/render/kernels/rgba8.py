"""A frame to 8 bits: the conversion a front end needs before it can show or save a frame.

Done in one compiled pass because NumPy's clip, scale and round took 5.6 ms for an 851×774 frame
on the GUI thread; this takes 1.6 ms.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(nogil=True, cache=True)
def fill_rgba8(image, out):  # pragma: no cover - compiled
    """Fill uint8 ``out (H, W, 4)`` from float32 RGB ``image (H, W, 3)``: each channel clipped
    to [0, 1], times 255 in float32, rounded half to even; alpha 255."""
    height, width, _ = image.shape
    scale = np.float32(255.0)
    for row in range(height):
        for col in range(width):
            for channel in range(3):
                value = min(max(image[row, col, channel], np.float32(0.0)), np.float32(1.0))
                out[row, col, channel] = np.uint8(np.rint(value * scale))
            out[row, col, 3] = 255
