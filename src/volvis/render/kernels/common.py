"""Helpers every kernel shares: which pixel a block casts, filling its block, Phong shading.

About Phong shading (specification §2.2.2): with the light at the eye, L = H = V = −ray direction
and N = −∇f/|∇f| (gradient divided by the spacing, so normals are right for anisotropic data),
``I = Ia + Id·kd·d + ks·d^n`` with ``d = max(0, N·L)`` (``|N·L|`` when two-sided). Samples whose
gradient is (near) zero keep their colour.
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Layout of the shading vector: ambient, light intensity, diffuse, specular, shininess,
#: two-sided (0/1), smallest gradient magnitude that is shaded.
SHADE_PARAMS = 7


@numba.njit(inline="always", cache=True)
def block_pixel(block_row, block_col, k, height, width):  # pragma: no cover - compiled
    """Image (row, column) of the pixel cast for block (block_row, block_col)."""
    return min(block_row * k + k // 2, height - 1), min(block_col * k + k // 2, width - 1)


@numba.njit(inline="always", cache=True)
def fill_block(image, block_row, block_col, k, r, g, b):  # pragma: no cover - compiled
    """Set the k×k block (clipped to the image) to colour (r, g, b)."""
    height, width, _ = image.shape
    for row in range(block_row * k, min(block_row * k + k, height)):
        for col in range(block_col * k, min(block_col * k + k, width)):
            image[row, col, 0] = r
            image[row, col, 1] = g
            image[row, col, 2] = b


@numba.njit(inline="always", cache=True)
def phong(gx, gy, gz, dx, dy, dz, rays, shade):  # pragma: no cover - compiled
    """Phong intensity for an index-space gradient and unit world ray direction (d); 1 if flat."""
    wx = gx * rays[18]
    wy = gy * rays[19]
    wz = gz * rays[20]
    norm = math.sqrt(wx * wx + wy * wy + wz * wz)
    if norm < shade[6]:
        return 1.0
    # N·L with N = -g/|g| and L = -d.
    cosine = (wx * dx + wy * dy + wz * dz) / norm
    if shade[5] > 0.5:
        cosine = abs(cosine)
    elif cosine < 0.0:
        cosine = 0.0
    return shade[0] + shade[1] * shade[2] * cosine + shade[3] * cosine ** shade[4]


def shade_vector(shading, value_range: tuple[float, float]) -> np.ndarray:
    """Pack a :class:`volvis.model.Shading` into the kernels' shading vector."""
    flat_gradient = 1e-6 * (value_range[1] - value_range[0] + 1.0)
    return np.array(
        [
            shading.ambient,
            shading.light_intensity,
            shading.diffuse,
            shading.specular,
            shading.shininess,
            1.0 if shading.two_sided else 0.0,
            flat_gradient,
        ]
    )
