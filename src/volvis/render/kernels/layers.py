"""Laying one premultiplied frame over another: the halves of a cut, and the caps.

About this technique: the over operator on premultiplied colour and opacity, pixel by pixel,
``C = s·C_top + (1 − s·A_top)·C_below`` (and ``A`` likewise where the frame below has an
opacity channel), where ``s`` scales the top frame's opacity (a cut's front half, ``cut.front.
opacity``; 1 for a cap). Done in one compiled pass over the rows in parallel, in place: NumPy's
whole-array arithmetic on the strided channels of two RGBA frames took 22 ms for an 565×774 frame
with a cut, this a fraction of a millisecond.
"""

from __future__ import annotations

import numba


@numba.njit(parallel=True, nogil=True, cache=True)
def lay_over(top, below, opacity):  # pragma: no cover - compiled
    """Lay float32 premultiplied RGBA ``top (H, W, 4)``, its opacity scaled by ``opacity``,
    over float32 ``below (H, W, 3 or 4)`` in place (RGB below: colour only)."""
    height, width, channels = below.shape
    for row in numba.prange(height):
        for col in range(width):
            rest = 1.0 - opacity * top[row, col, 3]
            for channel in range(channels):
                below[row, col, channel] = (
                    opacity * top[row, col, channel] + rest * below[row, col, channel]
                )
