"""Synthetic volumes: the built-in demo scan and small analytic phantoms for tests.

Every phantom is deterministic (analytic, or noise from a fixed seed), built with vectorised
NumPy, and returned as a :class:`volvis.model.Volume` whose metadata records
``{"format": "phantom", "phantom": <name>, ...parameters}``. :data:`PHANTOMS` maps each name to
its builder and :func:`make_phantom` builds one by name (the CLI's ``--phantom NAME``).
"""

from __future__ import annotations

import inspect
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import DTypeLike

from volvis.model import Volume
from volvis.model.volume import SUPPORTED_DTYPES

#: Design size of the demo: its feature sizes below are in voxels of a volume this big.
_DEMO_DESIGN_SIZE = 160
#: Smallest and largest demo edge length.
_DEMO_SIZE_RANGE = (64, 256)
#: Seed of the demo's noise.
_DEMO_SEED = 1994

# Demo voxel values (uint8 grey levels), see demo_volume's docstring.
_SHELL_VALUE = 120.0
_GLAZE_VALUE = 145.0
_COIN_VALUE = 180.0
_METAL_VALUE = 250.0
_GLASS_VALUE = 225.0
_BLOB_VALUE = 55.0
_NOISE_SIGMA = 3.0
_X_AXIS = np.array([1.0, 0.0, 0.0])
_Y_AXIS = np.array([0.0, 1.0, 0.0])
#: Width of a soft boundary (the 0..1 transition of an occupancy), voxels.
_EDGE_VOXELS = 2.0


# --------------------------------------------------------------------------- helpers


def _check_int(name: str, value: Any, low: int, high: int) -> int:
    """Return ``value`` if it is an integer in ``[low, high]``, else raise ValueError."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be in [{low}, {high}], got {value}")
    return int(value)


def _check_float(
    name: str, value: Any, low: float, high: float, *, open_low: bool = False
) -> float:
    """Return ``value`` as float if it is finite and in ``[low, high]`` (``(low, high]``)."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"{name} must be a number, got {value!r}")
    number = float(value)
    below = number <= low if open_low else number < low
    if not math.isfinite(number) or below or number > high:
        bracket = "(" if open_low else "["
        raise ValueError(f"{name} must be in {bracket}{low}, {high}], got {value}")
    return number


def _check_sequence(name: str, value: Any) -> tuple:
    """Return ``value`` as a tuple if it is a sequence (not a string), else raise ValueError."""
    if isinstance(value, str | bytes) or not hasattr(value, "__len__"):
        raise ValueError(f"{name} must be a sequence, got {value!r}")
    return tuple(value)


def _check_dtype(dtype: DTypeLike) -> np.dtype:
    """Return ``dtype`` as a supported volume dtype, else raise ValueError."""
    try:
        resolved = np.dtype(dtype)
    except TypeError as error:
        raise ValueError(f"dtype {dtype!r} is not a NumPy dtype") from error
    if resolved not in SUPPORTED_DTYPES:
        names = ", ".join(str(d) for d in SUPPORTED_DTYPES)
        raise ValueError(f"dtype {resolved} is not supported for volumes (use one of {names})")
    return resolved


def _check_fits(name: str, value: float, dtype: np.dtype) -> None:
    """Raise ValueError if ``value`` cannot be stored in ``dtype``."""
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        if not info.min <= value <= info.max:
            raise ValueError(f"{name} {value} does not fit {dtype} [{info.min}, {info.max}]")


def _to_dtype(values: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """Cast float ``values`` to ``dtype``, rounding (and clipping) for integer types."""
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        return np.clip(np.rint(values), info.min, info.max).astype(dtype)
    return values.astype(dtype)


def _unit_clamp(values: np.ndarray) -> np.ndarray:
    """Clamp ``values`` to [0, 1] in place (faster than ``np.clip`` on large arrays)."""
    np.maximum(values, 0.0, out=values)
    return np.minimum(values, 1.0, out=values)


def _smooth_occupancy(sdf: np.ndarray, width: float) -> np.ndarray:
    """Occupancy 1 inside (sdf < 0) to 0 outside, a smoothstep ``width`` voxels wide.

    ``sdf`` (a float array, signed distance in voxels) is overwritten.
    """
    np.multiply(sdf, -1.0 / width, out=sdf)
    np.add(sdf, 0.5, out=sdf)
    ramp = _unit_clamp(sdf)
    return ramp * ramp * (3.0 - 2.0 * ramp)


def _radial_distance(n: int) -> np.ndarray:
    """Distance of each voxel of an ``n``³ grid from its centre in voxels (float64, symmetric)."""
    offset = np.arange(n, dtype=np.float64) - (n - 1) / 2.0
    squared = offset**2
    return np.sqrt(squared[:, None, None] + squared[None, :, None] + squared[None, None, :])


def _shell_profile(distance: np.ndarray, inner: float, outer: float, soft: bool) -> np.ndarray:
    """Occupancy of the shell ``inner <= distance <= outer`` (soft: a 2-voxel smooth edge)."""
    if not soft:
        return ((distance >= inner) & (distance <= outer)).astype(np.float64)
    outside_outer = _smooth_occupancy(distance - outer, _EDGE_VOXELS)
    if inner <= 0.0:
        return outside_outer
    return outside_outer * (1.0 - _smooth_occupancy(distance - inner, _EDGE_VOXELS))


# --------------------------------------------------------------------------- analytic phantoms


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
    n = _check_int("n", n, 2, 512)
    radius_fraction = _check_float("radius_fraction", radius_fraction, 0.0, 0.5, open_low=True)
    resolved = _check_dtype(dtype)
    value = _check_float("value", value, -math.inf, math.inf)
    _check_fits("value", value, resolved)
    occupancy = _shell_profile(_radial_distance(n), 0.0, radius_fraction * n, bool(soft))
    params = {"n": n, "radius_fraction": radius_fraction, "value": value, "soft": bool(soft)}
    return _volume(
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
    n = _check_int("n", n, 4, 512)
    fractions = tuple(
        _check_float("radius_fractions", f, 0.0, 0.5, open_low=True)
        for f in _check_sequence("radius_fractions", radius_fractions)
    )
    resolved = _check_dtype(dtype)
    shell_values = tuple(
        _check_float("values", v, -math.inf, math.inf) for v in _check_sequence("values", values)
    )
    if not fractions or len(fractions) != len(shell_values):
        raise ValueError(
            f"radius_fractions and values need the same non-zero length, got "
            f"{len(fractions)} and {len(shell_values)}"
        )
    for v in shell_values:
        _check_fits("shell value", v, resolved)
    thickness = _check_float("thickness_voxels", thickness_voxels, 0.0, float(n), open_low=True)
    radii = [f * n for f in fractions]
    for inner_radius, outer_radius in itertools.pairwise(radii):
        if outer_radius - thickness <= inner_radius:
            raise ValueError(
                f"shells at radii {inner_radius:g} and {outer_radius:g} voxels overlap with "
                f"thickness_voxels={thickness:g}; radius_fractions must increase by more than that"
            )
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
    return _volume("nested_shells", _to_dtype(total, resolved), params)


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
        Number of voxels along (x, y, z), each 1..4096.
    axis
        ``"x"``, ``"y"`` or ``"z"``.
    dtype
        Voxel type; must hold the largest index exactly.

    Returns
    -------
    Volume
        ``data[k, j, i]`` equals ``i``, ``j`` or ``k`` for axis x, y or z.
    """
    entries = _check_sequence("shape_xyz", shape_xyz)
    if len(entries) != 3:
        raise ValueError(f"shape_xyz must have three entries (x, y, z), got {shape_xyz!r}")
    shape = tuple(_check_int("shape_xyz entry", s, 1, 4096) for s in entries)
    if axis not in ("x", "y", "z"):
        raise ValueError(f"axis must be 'x', 'y' or 'z', got {axis!r}")
    resolved = _check_dtype(dtype)
    axis_index = "xyz".index(axis)
    length = shape[axis_index]
    _check_fits("largest index", length - 1, resolved)
    nx, ny, nz = shape
    index_shape = [1, 1, 1]
    index_shape[2 - axis_index] = length
    data = np.broadcast_to(np.arange(length).reshape(index_shape), (nz, ny, nx)).astype(resolved)
    params = {"shape_xyz": shape, "axis": axis, "dtype": str(resolved)}
    return _volume("ramp", data, params)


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
    n = _check_int("n", n, 2, 512)
    alpha = _check_float("alpha", alpha, 0.0, 1e6)
    f_m = _check_float("f_m", f_m, 0.0, 1e6, open_low=True)
    coord = np.linspace(-1.0, 1.0, n)
    x, y, z = coord[None, None, :], coord[None, :, None], coord[:, None, None]
    rho_r = np.cos(2.0 * np.pi * f_m * np.cos(np.pi * np.sqrt(x * x + y * y) / 2.0))
    rho = (1.0 - np.sin(np.pi * z / 2.0) + alpha * (1.0 + rho_r)) / (2.0 * (1.0 + alpha))
    spacing = 2.0 / (n - 1)
    params = {"n": n, "alpha": alpha, "f_m": f_m}
    return _volume(
        "marschner_lobb",
        rho.astype(np.float32),
        params,
        spacing=(spacing,) * 3,
        origin=(-1.0, -1.0, -1.0),
    )


def _volume(
    name: str,
    data: np.ndarray,
    params: dict[str, Any],
    *,
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> Volume:
    """Wrap ``data`` as a phantom Volume with the standard metadata."""
    metadata = {"format": "phantom", "phantom": name, **params}
    return Volume(data=data, spacing=spacing, origin=origin, name=name, metadata=metadata)


# --------------------------------------------------------------------------- the demo scan


@dataclass(frozen=True)
class _Frame:
    """Voxel grid of the demo with feature sizes scaled from the design size."""

    size: int

    @property
    def scale(self) -> float:
        """Voxels of this grid per design voxel."""
        return self.size / _DEMO_DESIGN_SIZE

    def box(
        self, centre: tuple[float, float, float], half_extent: float
    ) -> tuple[tuple[slice, slice, slice], tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Index box around a design-space ``centre`` (x, y, z) and the local coordinates in it.

        Returns
        -------
        slices, (x, y, z)
            The slices into ``data[z, y, x]`` and broadcastable float32 coordinates of the box's
            voxels relative to ``centre``, in design voxels.
        """
        mid = (self.size - 1) / 2.0
        slices, coords = [], []
        for axis, c in enumerate(centre):
            lo = max(0, math.floor(mid + (c - half_extent) * self.scale))
            hi = min(self.size, math.ceil(mid + (c + half_extent) * self.scale) + 1)
            index = np.arange(lo, hi, dtype=np.float32)
            shape = [1, 1, 1]
            shape[2 - axis] = hi - lo
            coords.append(((index - mid) / self.scale - c).reshape(shape))
            slices.append(slice(lo, hi))
        return (slices[2], slices[1], slices[0]), (coords[0], coords[1], coords[2])


def _rotate(coords: tuple[np.ndarray, ...], matrix: np.ndarray) -> tuple[np.ndarray, ...]:
    """Apply ``matrix`` to broadcastable (x, y, z) coordinates."""
    x, y, z = coords
    return tuple(matrix[r, 0] * x + matrix[r, 1] * y + matrix[r, 2] * z for r in range(3))


def _ellipsoid_sdf(x, y, z, a: float, b: float, c: float) -> np.ndarray:
    """First-order signed distance to the ellipsoid with semi-axes (a, b, c), negative inside."""
    q = np.sqrt((x / a) ** 2 + (y / b) ** 2 + (z / c) ** 2)
    g = np.sqrt((x / (a * a)) ** 2 + (y / (b * b)) ** 2 + (z / (c * c)) ** 2)
    return (q - 1.0) * q / np.maximum(g, 1e-6)


def _cylinder_sdf(x, y, z, radius: float, half_height: float) -> np.ndarray:
    """Signed distance to a capped cylinder along the local y axis."""
    radial = np.sqrt(x * x + z * z) - radius
    axial = np.abs(y) - half_height
    outside = np.sqrt(np.maximum(radial, 0.0) ** 2 + np.maximum(axial, 0.0) ** 2)
    return outside + np.minimum(np.maximum(radial, axial), 0.0)


def _ball_sdf(x, y, z, radius: float) -> np.ndarray:
    """Signed distance to a ball around the local origin."""
    return np.sqrt(x * x + y * y + z * z) - radius


def _torus_sdf(x, y, z, major: float, minor: float) -> np.ndarray:
    """Signed distance to a torus around the local y axis."""
    ring = np.sqrt(x * x + z * z) - major
    return np.sqrt(ring * ring + y * y) - minor


def _box_sdf(x, y, z, half: tuple[float, float, float]) -> np.ndarray:
    """Signed distance to an axis-aligned box with half extents ``half``."""
    qx, qy, qz = np.abs(x) - half[0], np.abs(y) - half[1], np.abs(z) - half[2]
    outside = np.sqrt(np.maximum(qx, 0) ** 2 + np.maximum(qy, 0) ** 2 + np.maximum(qz, 0) ** 2)
    return outside + np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)


def _smooth_union(a: np.ndarray, b: np.ndarray, blend: float) -> np.ndarray:
    """Union of two signed distances with a fillet of radius ``blend`` (polynomial smooth min)."""
    h = np.clip(0.5 + 0.5 * (b - a) / blend, 0.0, 1.0)
    return b + (a - b) * h - blend * h * (1.0 - h)


# Demo anatomy in design voxels (x right / snout, y up, z towards the viewer), body centre first.
_BODY_CENTRE = (-6.0, 8.0, 0.0)
_BODY_AXES = (60.0, 44.0, 46.0)
_SHELL_VOXELS = 5.0
_RELIEF_VOXELS = 2.2


def _body_sdf(frame: _Frame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Outer (embossed) and inner signed distances of the body, and its glaze, over the grid.

    The outer surface carries the relief: raised dots on a lattice plus three ridges around the
    body, up to ``_RELIEF_VOXELS`` high. The glaze is 1 in the raised dots (0 elsewhere): they
    are painted with a denser pigment, so they show in a MIP too.
    """
    a, b, c = _BODY_AXES
    _, (x, y, z) = frame.box(_BODY_CENTRE, 2.0 * _DEMO_DESIGN_SIZE)  # the whole grid
    distance = _ellipsoid_sdf(x, y, z, a, b, c)
    k = 7.0 * math.pi
    dots = np.cos(k * x / a) * np.cos(k * y / b) * np.cos(k * z / c)
    dots = _unit_clamp((dots - 0.45) * 3.0)
    ridge_x = np.abs(x - 4.0)
    ridges = np.clip(1.0 - np.minimum(ridge_x, np.abs(ridge_x - 24.0)) / 2.5, 0.0, 1.0)
    outer = np.maximum(dots, ridges)
    outer *= -_RELIEF_VOXELS
    outer += distance
    glaze = _unit_clamp(distance * frame.scale)
    glaze *= _unit_clamp(_RELIEF_VOXELS + 1.0 - distance)
    glaze *= dots
    distance += _SHELL_VOXELS
    return outer, distance, glaze


@dataclass
class _Ceramic:
    """The pig's ceramic while it is modelled: signed distance and glaze over the whole grid."""

    frame: _Frame
    sdf: np.ndarray
    glaze: np.ndarray

    def add(self, centre, half_extent: float, part: Callable, blend: float = 4.0) -> None:
        """Unite the part ``part(x, y, z) -> sdf`` at ``centre`` with a fillet of ``blend``.

        The part itself is unglazed: the glaze fades out within a voxel of its surface.
        """
        slices, coords = self.frame.box(centre, half_extent + blend)
        distance = part(*coords)
        self.sdf[slices] = _smooth_union(self.sdf[slices], distance, blend)
        self.glaze[slices] *= _unit_clamp(distance * self.frame.scale)

    def cut(self, centre, half_extent: float, part: Callable) -> None:
        """Subtract the part ``part(x, y, z) -> sdf`` placed at ``centre``."""
        slices, coords = self.frame.box(centre, half_extent + 2.0)
        np.maximum(self.sdf[slices], -part(*coords), out=self.sdf[slices])


def _ceramic_sdf(frame: _Frame) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of the hollow ceramic pig (body, snout, ears, legs, tail, coin slot).

    Returns the signed distance in design voxels and the glaze of :func:`_body_sdf`.
    """
    bx, by, bz = _BODY_CENTRE
    a, b, _ = _BODY_AXES
    outer, inner, glaze = _body_sdf(frame)
    pig = _Ceramic(frame, outer, glaze)
    snout = (bx + a + 2.0, by - 4.0, bz)
    pig.add(snout, 16.0, lambda x, y, z: _cylinder_sdf(y, x, z, 15.0, 9.0), 5.0)
    for side in (-1.0, 1.0):
        nostril = (snout[0] + 9.0, snout[1], snout[2] + 5.5 * side)
        pig.cut(nostril, 5.0, lambda x, y, z: _cylinder_sdf(y, x, z, 2.8, 3.5))
        ear = (bx + 28.0, by + 38.0, bz + 24.0 * side)
        turn = _axis_rotation(_X_AXIS, -20.0 * side) @ _axis_rotation(_Y_AXIS, 25.0 * side)
        pig.add(ear, 16.0, lambda x, y, z, m=turn: _ear_sdf(*_rotate((x, y, z), m)))
        for front in (-1.0, 1.0):
            leg = (bx + 30.0 * front, by - 44.0, bz + 24.0 * side)
            pig.add(leg, 17.0, lambda x, y, z: _cylinder_sdf(x, y, z, 10.0, 15.0), 6.0)
    tail = (bx - a - 3.0, by + 10.0, bz)
    pig.add(tail, 9.0, lambda x, y, z: _torus_sdf(x, z, y, 5.0, 2.0), 2.0)
    np.maximum(pig.sdf, -inner, out=pig.sdf)
    pig.cut((bx - 4.0, by + b, bz), 16.0, lambda x, y, z: _box_sdf(x, y, z, (2.0, 12.0, 13.0)))
    return pig.sdf, pig.glaze


def _ear_sdf(x, y, z) -> np.ndarray:
    """A pointed, flat ear: a thin ellipsoid narrowed towards its tip (local y up)."""
    taper = 1.0 - 0.55 * np.clip(y / 12.0, 0.0, 1.0)
    return _ellipsoid_sdf(x / taper, y, z, 10.0, 13.0, 3.0)


def _axis_rotation(axis: np.ndarray, angle_deg: float) -> np.ndarray:
    """Rotation matrix by ``angle_deg`` about the unit vector ``axis`` (Rodrigues)."""
    theta = math.radians(angle_deg)
    kx, ky, kz = axis
    cross = np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]])
    return (
        np.eye(3) * math.cos(theta)
        + math.sin(theta) * cross
        + (1.0 - math.cos(theta)) * np.outer(axis, axis)
    )


def _resting(dx: float, dz: float, lift: float, tilt_deg: float = 0.0, spin_deg: float = 0.0):
    """Pose of an object lying on the cavity floor below ``dx, dz`` (offsets from the body centre).

    The object's local y axis follows the floor's inward normal, tilted by ``tilt_deg`` about a
    floor-plane axis at ``spin_deg``; its centre sits ``lift`` design voxels above the floor.

    Returns
    -------
    centre, rotation
        Design-space centre (x, y, z) and the world-to-local rotation for :func:`_paint`.
    """
    a, b, c = (axis - _SHELL_VOXELS for axis in _BODY_AXES)
    dy = -b * math.sqrt(max(0.0, 1.0 - (dx / a) ** 2 - (dz / c) ** 2))
    up = -np.array([dx / a**2, dy / b**2, dz / c**2])
    up /= np.linalg.norm(up)
    side = np.array([1.0, 0.0, 0.0]) - up[0] * up
    side /= np.linalg.norm(side)
    front = np.cross(side, up)
    spin = math.radians(spin_deg)
    turn = _axis_rotation(math.cos(spin) * side + math.sin(spin) * front, tilt_deg)
    rotation = np.stack([turn @ side, turn @ up, turn @ front]).astype(np.float32)
    floor = np.array(_BODY_CENTRE) + np.array([dx, dy, dz])
    return tuple(float(v) for v in floor + lift * up), rotation


# Coins: (dx, dz) from the body centre, lift above the floor, tilt, tilt direction (degrees).
_COINS = (
    (-14.0, 10.0, 3.5, 0.0, 0.0),
    (-13.0, 9.0, 7.2, 4.0, 30.0),
    (-15.0, 11.0, 10.9, 5.0, 200.0),
    (-13.5, 10.0, 14.6, 3.0, 100.0),
    (16.0, -12.0, 5.5, 12.0, 60.0),
    (0.0, -16.0, 4.5, 8.0, 0.0),
    (24.0, 10.0, 10.0, 45.0, 250.0),
    (-32.0, -6.0, 7.0, 25.0, 90.0),
)


def _on_body_surface(dx: float, dy: float, side: float, out: float) -> tuple[float, float, float]:
    """Point ``out`` design voxels outside the body surface at ``dx, dy``, z side ``side`` (±1)."""
    a, b, c = _BODY_AXES
    dz = side * c * math.sqrt(max(0.0, 1.0 - (dx / a) ** 2 - (dy / b) ** 2))
    normal = np.array([dx / a**2, dy / b**2, dz / c**2])
    point = np.array(_BODY_CENTRE) + np.array([dx, dy, dz]) + out * normal / np.linalg.norm(normal)
    return (float(point[0]), float(point[1]), float(point[2]))


def _contents(frame: _Frame, values: np.ndarray) -> None:
    """Paint the contents into ``values`` (max-composited): coins, metal, glass eyes, a sponge."""
    bx, by, bz = _BODY_CENTRE
    for dx, dz, lift, tilt, spin in _COINS:
        centre, rotation = _resting(dx, dz, lift, tilt, spin)
        _paint(values, frame, centre, 12.0, _COIN_VALUE, _coin_sdf, rotation)
    centre, rotation = _resting(6.0, 6.0, 4.5, 8.0, 90.0)
    key_ring = partial(_torus_sdf, major=10.0, minor=1.8)
    _paint(values, frame, centre, 14.0, _METAL_VALUE, key_ring, rotation)
    centre, _ = _resting(-30.0, 16.0, 7.0)
    _paint(values, frame, centre, 7.0, _METAL_VALUE, partial(_ball_sdf, radius=5.5))
    for side in (-1.0, 1.0):
        eye = _on_body_surface(48.0, 18.0, side, 1.0)
        _paint(values, frame, eye, 5.0, _GLASS_VALUE, partial(_ball_sdf, radius=3.5))
    _paint_blob(values, frame, (bx + 14.0, by + 4.0, bz - 6.0), 15.0)


def _coin_sdf(x, y, z) -> np.ndarray:
    """A coin of radius 11 lying in the local x-z plane, with a raised rim."""
    disc = _cylinder_sdf(x, y, z, 10.0, 1.3)
    return np.minimum(disc, _torus_sdf(x, y, z, 9.2, 1.8))


def _paint(values, frame, centre, half_extent, value, part, rotation=None) -> None:
    """Max-composite ``value`` times the soft occupancy of ``part(x, y, z) -> sdf`` at ``centre``.

    ``rotation`` (world to local, 3×3) turns the part; ``half_extent`` bounds it (design voxels).
    """
    slices, coords = frame.box(centre, half_extent)
    if rotation is not None:
        coords = _rotate(coords, rotation)
    distance = part(*coords).astype(np.float32, copy=False)
    occupancy = _smooth_occupancy(distance * frame.scale, _EDGE_VOXELS)
    np.maximum(values[slices], value * occupancy, out=values[slices])


def _paint_blob(values, frame, centre, radius) -> None:
    """A soft, lumpy blob (a sponge) whose density falls smoothly from its core to its rim."""
    slices, (x, y, z) = frame.box(centre, radius * 1.3)
    r = np.sqrt(x * x + y * y + z * z)
    lumps = 0.12 * np.sin(0.45 * x + 1.0) * np.sin(0.4 * y + 2.0) * np.sin(0.5 * z + 0.5)
    surface = radius * (1.0 + lumps + 0.08 * np.sin(0.3 * (x + y - z)))
    profile = _smooth_occupancy((r - surface) * frame.scale, 4.0 * _EDGE_VOXELS)
    density = profile * (0.75 + 0.25 * np.clip(1.0 - r / radius, 0.0, 1.0))
    np.maximum(values[slices], _BLOB_VALUE * density, out=values[slices])


def demo_volume(size: int = 160) -> Volume:
    """The built-in demo scan: a ceramic piggy bank with coins, metal and a sponge inside.

    A ``size``³ uint8 volume, spacing (1, 1, 1), deterministic (noise seed 1994). Like a scan,
    its first image row (y = 0) is the top: the pig faces +x (snout right in the default view),
    its back with the coin slot is at small y and it stands on four legs towards large y.
    Anatomy, by value (all boundaries soft, about 2 voxels wide; Gaussian noise of σ ≈ 3
    inside objects, air exactly 0):

    - 0: air, around the pig and inside its hollow body (about 90 % of the voxels).
    - about 45 (40–55): a soft, lumpy sponge floating in the cavity, densest in its core, with
      a wide (about 8 voxels) soft rim.
    - about 120 (110–130): the ceramic shell, 5 voxels thick, its outer surface embossed with a
      lattice of raised dots and three ridges around the body (up to 2.2 voxels high); the
      snout (with two nostril holes), ears, legs and curly tail are solid ceramic; a coin slot
      cuts through the top. The raised dots carry a denser glaze, about 145, so they show in a
      MIP as well.
    - about 180 (170–190): eight coins with raised rims lying on the floor of the cavity, four
      of them stacked.
    - about 225: two glass eyes set into the shell.
    - about 250 (240–255): metal: a key ring and a steel ball.

    Parameters
    ----------
    size
        Edge length in voxels (64..256); features scale with it (designed at 160).
    """
    size = _check_int("size", size, *_DEMO_SIZE_RANGE)
    frame = _Frame(size)
    sdf, glaze = _ceramic_sdf(frame)
    sdf *= frame.scale
    values = _smooth_occupancy(sdf, _EDGE_VOXELS)
    glaze *= _GLAZE_VALUE - _SHELL_VALUE
    glaze += _SHELL_VALUE
    values *= glaze
    _contents(frame, values)
    _add_noise(values, _DEMO_SEED)
    data = np.empty(values.shape, dtype=np.uint8)
    np.rint(values, out=values)
    np.clip(values, 0.0, 255.0, out=values)
    data[...] = values[:, ::-1, :]  # built with y up; stored like a scan, first row on top
    return _volume("demo", data, {"size": size, "seed": _DEMO_SEED})


def _add_noise(values: np.ndarray, seed: int) -> None:
    """Add seeded Gaussian noise inside objects; weight fades to 0 in air, keeping air exactly 0."""
    flat = values.reshape(-1)
    inside = np.flatnonzero(flat)
    noise = np.random.default_rng(seed).standard_normal(inside.size, dtype=np.float32)
    noise *= np.minimum(flat[inside], 30.0) * (_NOISE_SIGMA / 30.0)
    flat[inside] += noise


# --------------------------------------------------------------------------- registry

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
