"""Leap maps (``volvis.render.blocks.leap_distances``): each entry is the largest skippable cube
from its block onwards in its octant of ray directions."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.render.blocks import MAX_LEAP, coarser, leap_distances, octant_signs


def _cube_is_skippable(skippable: np.ndarray, block, side: int, signs) -> bool:
    """Whether every block ``block + (i·sx, j·sy, k·sz)``, 0 ≤ i, j, k < side, inside the grid
    is skippable (brute force)."""
    z, y, x = block
    sx, sy, sz = signs
    for k in range(side):
        for j in range(side):
            for i in range(side):
                zz, yy, xx = z + k * sz, y + j * sy, x + i * sx
                inside = 0 <= zz < skippable.shape[0] and 0 <= yy < skippable.shape[1]
                if inside and 0 <= xx < skippable.shape[2] and not skippable[zz, yy, xx]:
                    return False
    return True


@pytest.mark.parametrize("fill", [0.08, 0.3, 0.7])
def test_every_leap_is_the_largest_skippable_cube_ahead(fill):
    rng = np.random.default_rng(int(fill * 100))
    skippable = rng.random((7, 9, 11)) > fill
    leaps = leap_distances(skippable)
    assert leaps.shape == (8, 7, 9, 11) and leaps.dtype == np.uint8
    for octant in range(8):
        signs = octant_signs(octant)
        for block in np.ndindex(skippable.shape):
            side = int(leaps[octant][block])
            if not skippable[block]:
                assert side == 0
                continue
            assert 1 <= side <= MAX_LEAP
            assert _cube_is_skippable(skippable, block, side, signs)
            if side < MAX_LEAP:
                assert not _cube_is_skippable(skippable, block, side + 1, signs)


def test_an_empty_grid_leaps_as_far_as_allowed():
    leaps = leap_distances(np.ones((3, 4, 5), dtype=bool))
    assert np.all(leaps == MAX_LEAP)


def test_the_coarser_map_keeps_every_block_to_sample():
    rng = np.random.default_rng(3)
    skippable = rng.random((5, 6, 7)) > 0.1
    start = coarser(leap_distances(skippable))
    assert start.shape == (3, 3, 4)
    for z, y, x in zip(*np.nonzero(~skippable), strict=True):
        assert start[z // 2, y // 2, x // 2] == 0
    assert start.sum() == sum(
        skippable[2 * z : 2 * z + 2, 2 * y : 2 * y + 2, 2 * x : 2 * x + 2].all()
        for z, y, x in np.ndindex(start.shape)
    )
