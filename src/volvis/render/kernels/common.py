"""Helpers several techniques share: the grey window and Phong shading.

About Phong shading (specification §2.2.2): with the light at the eye, L = H = V = −ray direction
and N = −∇f/|∇f| (gradient divided by the spacing, so normals are right for anisotropic data),
``I = Ia + Id·kd·d + ks·d^n`` with ``d = max(0, N·L)`` (``|N·L|`` when two-sided). Samples whose
gradient is (near) zero keep their colour.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from volvis.render.sampling import FASTMATH


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def grey(value, window_low, window_scale):  # pragma: no cover - compiled
    """Grey level of ``value`` in the window starting at ``window_low`` (scale = 1 / width)."""
    return min(max((value - window_low) * window_scale, 0.0), 1.0)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def phong(gx, gy, gz, dx, dy, dz, shade):  # pragma: no cover - compiled
    """Phong intensity for an index-space gradient and unit world ray direction (d); 1 if flat."""
    wx = gx * shade[7]
    wy = gy * shade[8]
    wz = gz * shade[9]
    norm = math.sqrt(wx * wx + wy * wy + wz * wz)
    if norm < shade[6]:
        return 1.0
    # N·L with N = -g/|g| and L = -d.
    cosine = (wx * dx + wy * dy + wz * dz) / norm
    if shade[5] > 0.5:
        cosine = abs(cosine)
    elif cosine < 0.0:
        cosine = 0.0
    return shade[0] + shade[1] * shade[2] * cosine + shade[3] * power(cosine, shade[4])


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def power(base, exponent):  # pragma: no cover - compiled
    """``base ** exponent``, by repeated squaring when the exponent is a small whole number
    (Phong's shininess usually is), which is several times faster than ``pow``."""
    n = int(exponent)
    if n != exponent or n < 0 or n > 64:
        return base**exponent
    result = 1.0
    while n > 0:
        if n & 1:
            result *= base
        base *= base
        n >>= 1
    return result


def shade_vector(shading, value_range: tuple[float, float], spacing) -> np.ndarray:
    """Pack a :class:`volvis.model.Shading` into the kernels' shading vector: ambient, light
    intensity, diffuse, specular, shininess, two-sided (0/1), the smallest gradient magnitude
    that is shaded, then 1 / spacing (x, y, z)."""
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
            *(1.0 / np.asarray(spacing, dtype=np.float64)),
        ]
    )
