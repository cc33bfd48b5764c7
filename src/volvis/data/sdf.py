"""Signed distances of simple shapes, in voxels, and the soft occupancy they give on a grid.

Distances are negative inside; an occupancy goes from 1 inside to 0 outside over
:data:`EDGE_VOXELS`, so boundaries look like a scan's (and have gradients to shade).
"""

from __future__ import annotations

import math

import numpy as np

#: Width of a soft boundary (the 0..1 transition of an occupancy), voxels.
EDGE_VOXELS = 2.0


def unit_clamp(values: np.ndarray) -> np.ndarray:
    """Clamp ``values`` to [0, 1] in place (faster than ``np.clip`` on large arrays)."""
    np.maximum(values, 0.0, out=values)
    return np.minimum(values, 1.0, out=values)


def smooth_occupancy(sdf: np.ndarray, width: float) -> np.ndarray:
    """Occupancy 1 inside (sdf < 0) to 0 outside, a smoothstep ``width`` voxels wide.

    ``sdf`` (a float array, signed distance in voxels) is overwritten.
    """
    np.multiply(sdf, -1.0 / width, out=sdf)
    np.add(sdf, 0.5, out=sdf)
    ramp = unit_clamp(sdf)
    return ramp * ramp * (3.0 - 2.0 * ramp)


def rotate(coords: tuple[np.ndarray, ...], matrix: np.ndarray) -> tuple[np.ndarray, ...]:
    """Apply ``matrix`` to broadcastable (x, y, z) coordinates."""
    x, y, z = coords
    return tuple(matrix[r, 0] * x + matrix[r, 1] * y + matrix[r, 2] * z for r in range(3))


def axis_rotation(axis: np.ndarray, angle_deg: float) -> np.ndarray:
    """Rotation matrix by ``angle_deg`` about the unit vector ``axis`` (Rodrigues)."""
    theta = math.radians(angle_deg)
    kx, ky, kz = axis
    cross = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    return (
        np.eye(3) * math.cos(theta)
        + math.sin(theta) * cross
        + (1.0 - math.cos(theta)) * np.outer(axis, axis)
    )


def ellipsoid_sdf(x, y, z, a: float, b: float, c: float) -> np.ndarray:
    """First-order signed distance to the ellipsoid with semi-axes (a, b, c), negative inside."""
    q = np.sqrt((x / a) ** 2 + (y / b) ** 2 + (z / c) ** 2)
    g = np.sqrt((x / (a * a)) ** 2 + (y / (b * b)) ** 2 + (z / (c * c)) ** 2)
    return (q - 1.0) * q / np.maximum(g, 1e-6)


def cylinder_sdf(x, y, z, radius: float, half_height: float) -> np.ndarray:
    """Signed distance to a capped cylinder along the local y axis."""
    radial = np.sqrt(x * x + z * z) - radius
    axial = np.abs(y) - half_height
    outside = np.sqrt(np.maximum(radial, 0.0) ** 2 + np.maximum(axial, 0.0) ** 2)
    return outside + np.minimum(np.maximum(radial, axial), 0.0)


def ball_sdf(x, y, z, radius: float) -> np.ndarray:
    """Signed distance to a ball around the local origin."""
    return np.sqrt(x * x + y * y + z * z) - radius


def torus_sdf(x, y, z, major: float, minor: float) -> np.ndarray:
    """Signed distance to a torus around the local y axis."""
    ring = np.sqrt(x * x + z * z) - major
    return np.sqrt(ring * ring + y * y) - minor


def box_sdf(x, y, z, half: tuple[float, float, float]) -> np.ndarray:
    """Signed distance to an axis-aligned box with half extents ``half``."""
    qx, qy, qz = np.abs(x) - half[0], np.abs(y) - half[1], np.abs(z) - half[2]
    outside = np.sqrt(np.maximum(qx, 0) ** 2 + np.maximum(qy, 0) ** 2 + np.maximum(qz, 0) ** 2)
    return outside + np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)


def smooth_union(a: np.ndarray, b: np.ndarray, blend: float) -> np.ndarray:
    """Union of two signed distances with a fillet of radius ``blend`` (polynomial smooth min)."""
    h = np.clip(0.5 + 0.5 * (b - a) / blend, 0.0, 1.0)
    return b + (a - b) * h - blend * h * (1.0 - h)
