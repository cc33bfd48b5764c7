"""Analytic phantoms, exact test volumes, and every built-in volume by name.

Every phantom is deterministic (analytic, or noise from a fixed seed), built with vectorised
NumPy, and returned as a :class:`volvis.model.Volume` whose metadata records
``{"format": "phantom", "phantom": <name>, ...parameters}``. :data:`PHANTOMS` maps each name to
its builder (the demo scan of :mod:`volvis.data.demo` among them) and :func:`make_phantom` builds
one by name (the CLI's ``--phantom NAME``).
"""

from __future__ import annotations

import inspect
import itertools
import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import DTypeLike

from volvis.data.demo import demo_volume
from volvis.data.parameters import (
    check_dtype,
    check_fits,
    check_float,
    check_grid,
    check_int,
    check_sequence,
    phantom_volume,
)
from volvis.data.sdf import EDGE_VOXELS, smooth_occupancy
from volvis.model import Volume

#: Peak memory of each builder per voxel, float64 temporaries included (measured, plus margin).
_WORK_BYTES_PER_VOXEL = {"sphere": 48, "nested_shells": 64, "ramp": 16, "marschner_lobb": 16}


def _to_dtype(values: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """Cast float ``values`` to ``dtype``, rounding (and clipping) for integer types."""
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        return np.clip(np.rint(values), info.min, info.max).astype(dtype)
    return values.astype(dtype)


def _radial_distance(n: int) -> np.ndarray:
    """Distance of each voxel of an ``n``³ grid from its centre in voxels (float64, symmetric)."""
    offset = np.arange(n, dtype=np.float64) - (n - 1) / 2.0
    squared = offset**2
    return np.sqrt(squared[:, None, None] + squared[None, :, None] + squared[None, None, :])


def _shell_profile(distance: np.ndarray, inner: float, outer: float, soft: bool) -> np.ndarray:
    """Occupancy of the shell ``inner <= distance <= outer`` (soft: a 2-voxel smooth edge)."""
    if not soft:
        return ((distance >= inner) & (distance <= outer)).astype(np.float64)
    outside_outer = smooth_occupancy(distance - outer, EDGE_VOXELS)
    if inner <= 0.0:
        return outside_outer
    return outside_outer * (1.0 - smooth_occupancy(distance - inner, EDGE_VOXELS))


def sphere(
    n: int = 32,
    *,
    radius_fraction: float = 0.35,
    value: float = 200,
    dtype: DTypeLike = np.uint8,
    soft: bool = True,
) -> Volume:
    """A solid ball of one value in the centre of an ``n``³ grid of zeros.

    Parameters
    ----------
    n
        Edge length in voxels (2..512).
    radius_fraction
        Radius as a fraction of ``n`` (0 < f <= 0.5).
    value
        Value inside the ball; must fit ``dtype``.
    dtype
        Voxel type (a supported volume dtype).
    soft
        Smooth 2-voxel edge (True) or a binary step at the radius (False).

    Returns
    -------
    Volume
        Symmetric under every flip and axis permutation; spacing (1, 1, 1).
    """
    n = check_int("n", n, 2, 512)
    radius_fraction = check_float("radius_fraction", radius_fraction, 0.0, 0.5, open_low=True)
    resolved = check_dtype(dtype)
    value = check_float("value", value, -math.inf, math.inf)
    check_fits("value", value, resolved)
    check_grid((n, n, n), _WORK_BYTES_PER_VOXEL["sphere"])
    occupancy = _shell_profile(_radial_distance(n), 0.0, radius_fraction * n, bool(soft))
    params = {"n": n, "radius_fraction": radius_fraction, "value": value, "soft": bool(soft)}
    return phantom_volume(
        "sphere", _to_dtype(occupancy * value, resolved), params | {"dtype": str(resolved)}
    )


def nested_shells(
    n: int = 48,
    *,
    radius_fractions: tuple[float, ...] = (0.15, 0.3, 0.45),
    values: tuple[float, ...] = (250, 170, 90),
    thickness_voxels: float = 3.0,
    dtype: DTypeLike = np.uint8,
    soft: bool = True,
) -> Volume:
    """Concentric hollow spherical shells of different values, air between them.

    Parameters
    ----------
    n
        Edge length in voxels (4..512).
    radius_fractions
        Outer radius of each shell as a fraction of ``n``, strictly increasing, at most 0.5.
    values
        Value of each shell (same length as ``radius_fractions``); each must fit ``dtype``.
    thickness_voxels
        Radial thickness of every shell, voxels; must leave a gap between neighbouring shells.
    dtype
        Voxel type (a supported volume dtype).
    soft
        Smooth 2-voxel edges (True) or binary steps (False).

    Returns
    -------
    Volume
        Shell ``i`` occupies radii ``[r_i - thickness_voxels, r_i]`` with ``r_i = f_i * n``.
    """
    n = check_int("n", n, 4, 512)
    fractions = tuple(
        check_float("radius_fractions", f, 0.0, 0.5, open_low=True)
        for f in check_sequence("radius_fractions", radius_fractions)
    )
    resolved = check_dtype(dtype)
    shell_values = tuple(
        check_float("values", v, -math.inf, math.inf) for v in check_sequence("values", values)
    )
    if not fractions or len(fractions) != len(shell_values):
        raise ValueError(
            f"radius_fractions and values need the same non-zero length, got "
            f"{len(fractions)} and {len(shell_values)}"
        )
    for v in shell_values:
        check_fits("shell value", v, resolved)
    thickness = check_float("thickness_voxels", thickness_voxels, 0.0, float(n), open_low=True)
    radii = [f * n for f in fractions]
    for inner_radius, outer_radius in itertools.pairwise(radii):
        if outer_radius - thickness <= inner_radius:
            raise ValueError(
                f"shells at radii {inner_radius:g} and {outer_radius:g} voxels overlap with "
                f"thickness_voxels={thickness:g}; radius_fractions must increase by more than that"
            )
    check_grid((n, n, n), _WORK_BYTES_PER_VOXEL["nested_shells"])
    distance = _radial_distance(n)
    total = np.zeros_like(distance)
    for radius, value in zip(radii, shell_values, strict=True):
        total += value * _shell_profile(distance, radius - thickness, radius, bool(soft))
    params = {
        "n": n,
        "radius_fractions": fractions,
        "values": shell_values,
        "thickness_voxels": thickness,
        "soft": bool(soft),
        "dtype": str(resolved),
    }
    return phantom_volume("nested_shells", _to_dtype(total, resolved), params)


def ramp(
    shape_xyz: tuple[int, int, int] = (16, 12, 8),
    *,
    axis: str = "x",
    dtype: DTypeLike = np.float32,
) -> Volume:
    """A linear ramp: each voxel's value is its index along ``axis`` (exactly).

    Parameters
    ----------
    shape_xyz
        Number of voxels along (x, y, z), each 1..4096, at most 512³ in all.
    axis
        ``"x"``, ``"y"`` or ``"z"``.
    dtype
        Voxel type; must hold the largest index exactly.

    Returns
    -------
    Volume
        ``data[k, j, i]`` equals ``i``, ``j`` or ``k`` for axis x, y or z.
    """
    entries = check_sequence("shape_xyz", shape_xyz)
    if len(entries) != 3:
        raise ValueError(f"shape_xyz must have three entries (x, y, z), got {shape_xyz!r}")
    shape = tuple(check_int("shape_xyz entry", s, 1, 4096) for s in entries)
    if axis not in ("x", "y", "z"):
        raise ValueError(f"axis must be 'x', 'y' or 'z', got {axis!r}")
    resolved = check_dtype(dtype)
    axis_index = "xyz".index(axis)
    length = shape[axis_index]
    check_fits("largest index", length - 1, resolved)
    check_grid(shape, _WORK_BYTES_PER_VOXEL["ramp"])
    nx, ny, nz = shape
    index_shape = [1, 1, 1]
    index_shape[2 - axis_index] = length
    data = np.broadcast_to(np.arange(length).reshape(index_shape), (nz, ny, nx)).astype(resolved)
    params = {"shape_xyz": shape, "axis": axis, "dtype": str(resolved)}
    return phantom_volume("ramp", data, params)


def marschner_lobb(n: int = 41, *, alpha: float = 0.25, f_m: float = 6.0) -> Volume:
    """The Marschner–Lobb test signal (1994) sampled on an ``n``³ grid over [-1, 1]³.

    ``ρ(x, y, z) = (1 − sin(πz/2) + α(1 + ρ_r(√(x² + y²)))) / (2(1 + α))`` with
    ``ρ_r(r) = cos(2π f_M cos(πr/2))``; values lie in [0, 1] (float32). The usual iso value
    is 0.5. Voxel ``(i, j, k)`` sits at ``-1 + 2 * index / (n - 1)``: spacing ``2 / (n - 1)``
    and origin (-1, -1, -1), so world coordinates are the signal's.

    Parameters
    ----------
    n
        Samples per axis (2..512); the paper uses 41.
    alpha
        Weight of the radial ripple (>= 0).
    f_m
        Frequency of the ripple (> 0).
    """
    n = check_int("n", n, 2, 512)
    alpha = check_float("alpha", alpha, 0.0, 1e6)
    f_m = check_float("f_m", f_m, 0.0, 1e6, open_low=True)
    check_grid((n, n, n), _WORK_BYTES_PER_VOXEL["marschner_lobb"])
    coord = np.linspace(-1.0, 1.0, n)
    x, y, z = coord[None, None, :], coord[None, :, None], coord[:, None, None]
    rho_r = np.cos(2.0 * np.pi * f_m * np.cos(np.pi * np.sqrt(x * x + y * y) / 2.0))
    rho = (1.0 - np.sin(np.pi * z / 2.0) + alpha * (1.0 + rho_r)) / (2.0 * (1.0 + alpha))
    spacing = 2.0 / (n - 1)
    params = {"n": n, "alpha": alpha, "f_m": f_m}
    return phantom_volume(
        "marschner_lobb",
        rho.astype(np.float32),
        params,
        spacing=(spacing,) * 3,
        origin=(-1.0, -1.0, -1.0),
    )


# --------------------------------------------------------------------------- by name

#: Every phantom by name: what ``--phantom NAME`` offers.
PHANTOMS: dict[str, Callable[..., Volume]] = {
    "demo": demo_volume,
    "sphere": sphere,
    "nested_shells": nested_shells,
    "ramp": ramp,
    "marschner_lobb": marschner_lobb,
}


def make_phantom(name: str, **params: Any) -> Volume:
    """Build the phantom called ``name`` (``-`` may stand for ``_``) with keyword ``params``.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones), an unknown parameter (it lists
        the accepted ones) or an invalid parameter value.
    """
    key = name.strip().lower().replace("-", "_")
    if key not in PHANTOMS:
        raise ValueError(f"unknown phantom {name!r}; known phantoms: {', '.join(sorted(PHANTOMS))}")
    builder = PHANTOMS[key]
    accepted = list(inspect.signature(builder).parameters)
    unknown = sorted(set(params) - set(accepted))
    if unknown:
        raise ValueError(
            f"phantom {key!r} has no parameter {', '.join(unknown)}; "
            f"accepted: {', '.join(accepted)}"
        )
    return builder(**params)
