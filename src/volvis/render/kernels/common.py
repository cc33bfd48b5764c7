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

from volvis.render.rays import VEC3, record
from volvis.render.sampling import FASTMATH

#: Phong's constants as the kernels read them (a NumPy record, see ``rays.record``; built by
#: ``shade_of`` from a :class:`volvis.model.Shading`): gradients shorter than
#: ``flat_gradient`` (value units per voxel) keep the sample's colour; ``inverse_spacing``
#: (1 / voxel spacing) turns index-space gradients into world-space normals.
SHADE = np.dtype(
    [
        ("ambient", "f8"),
        ("light_intensity", "f8"),
        ("diffuse", "f8"),
        ("specular", "f8"),
        ("shininess", "f8"),
        ("two_sided", "?"),
        ("flat_gradient", "f8"),
        ("inverse_spacing", VEC3),
    ]
)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def grey(value, window_low, window_scale):  # pragma: no cover - compiled
    """Grey level of ``value`` in the window starting at ``window_low`` (scale = 1 / width)."""
    return min(max((value - window_low) * window_scale, 0.0), 1.0)


@numba.njit(inline="always", cache=True, fastmath=FASTMATH)
def phong(gx, gy, gz, dx, dy, dz, shade):  # pragma: no cover - compiled
    """Phong intensity for an index-space gradient and unit world ray direction (d), with the
    constants ``shade`` (a ``SHADE`` record); 1 if flat."""
    wx = gx * shade.inverse_spacing.x
    wy = gy * shade.inverse_spacing.y
    wz = gz * shade.inverse_spacing.z
    norm = math.sqrt(wx * wx + wy * wy + wz * wz)
    if norm < shade.flat_gradient:
        return 1.0
    # N·L with N = -g/|g| and L = -d.
    cosine = (wx * dx + wy * dy + wz * dz) / norm
    if shade.two_sided:
        cosine = abs(cosine)
    elif cosine < 0.0:
        cosine = 0.0
    return (
        shade.ambient
        + shade.light_intensity * shade.diffuse * cosine
        + shade.specular * power(cosine, shade.shininess)
    )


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


def shade_of(shading, value_range: tuple[float, float], spacing) -> np.ndarray:
    """The kernels' ``SHADE`` record (a one-element array) of a :class:`volvis.model.Shading`
    for a volume with this value range and spacing."""
    return record(
        SHADE,
        ambient=shading.ambient,
        light_intensity=shading.light_intensity,
        diffuse=shading.diffuse,
        specular=shading.specular,
        shininess=shading.shininess,
        two_sided=shading.two_sided,
        flat_gradient=1e-6 * (value_range[1] - value_range[0] + 1.0),
        inverse_spacing=1.0 / np.asarray(spacing, dtype=np.float64),
    )
