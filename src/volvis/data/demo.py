"""The built-in demo scan: a sculpted ceramic piggy bank with coins, metal and a sponge inside."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np

from volvis.data.parameters import check_grid, check_int, phantom_volume
from volvis.data.sdf import (
    EDGE_VOXELS,
    axis_rotation,
    ball_sdf,
    box_sdf,
    cylinder_sdf,
    ellipsoid_sdf,
    rotate,
    smooth_occupancy,
    smooth_union,
    torus_sdf,
    unit_clamp,
)
from volvis.model import Volume

#: Design size of the demo: its feature sizes below are in voxels of a volume this big.
_DEMO_DESIGN_SIZE = 160
#: Smallest and largest demo edge length.
_DEMO_SIZE_RANGE = (64, 256)
#: Seed of the demo's noise.
_DEMO_SEED = 1994
#: Peak memory of building the demo per voxel, float32 temporaries included (measured 20).
_DEMO_WORK_BYTES_PER_VOXEL = 24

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
    distance = ellipsoid_sdf(x, y, z, a, b, c)
    k = 7.0 * math.pi
    dots = np.cos(k * x / a) * np.cos(k * y / b) * np.cos(k * z / c)
    dots = unit_clamp((dots - 0.45) * 3.0)
    ridge_x = np.abs(x - 4.0)
    ridges = np.clip(1.0 - np.minimum(ridge_x, np.abs(ridge_x - 24.0)) / 2.5, 0.0, 1.0)
    outer = np.maximum(dots, ridges)
    outer *= -_RELIEF_VOXELS
    outer += distance
    glaze = unit_clamp(distance * frame.scale)
    glaze *= unit_clamp(_RELIEF_VOXELS + 1.0 - distance)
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
        self.sdf[slices] = smooth_union(self.sdf[slices], distance, blend)
        self.glaze[slices] *= unit_clamp(distance * self.frame.scale)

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
    pig.add(snout, 16.0, lambda x, y, z: cylinder_sdf(y, x, z, 15.0, 9.0), 5.0)
    for side in (-1.0, 1.0):
        nostril = (snout[0] + 9.0, snout[1], snout[2] + 5.5 * side)
        pig.cut(nostril, 5.0, lambda x, y, z: cylinder_sdf(y, x, z, 2.8, 3.5))
        ear = (bx + 28.0, by + 38.0, bz + 24.0 * side)
        turn = axis_rotation(_X_AXIS, -20.0 * side) @ axis_rotation(_Y_AXIS, 25.0 * side)
        pig.add(ear, 16.0, lambda x, y, z, m=turn: _ear_sdf(*rotate((x, y, z), m)))
        for front in (-1.0, 1.0):
            leg = (bx + 30.0 * front, by - 44.0, bz + 24.0 * side)
            pig.add(leg, 17.0, lambda x, y, z: cylinder_sdf(x, y, z, 10.0, 15.0), 6.0)
    tail = (bx - a - 3.0, by + 10.0, bz)
    pig.add(tail, 9.0, lambda x, y, z: torus_sdf(x, z, y, 5.0, 2.0), 2.0)
    np.maximum(pig.sdf, -inner, out=pig.sdf)
    pig.cut((bx - 4.0, by + b, bz), 16.0, lambda x, y, z: box_sdf(x, y, z, (2.0, 12.0, 13.0)))
    return pig.sdf, pig.glaze


def _ear_sdf(x, y, z) -> np.ndarray:
    """A pointed, flat ear: a thin ellipsoid narrowed towards its tip (local y up)."""
    taper = 1.0 - 0.55 * np.clip(y / 12.0, 0.0, 1.0)
    return ellipsoid_sdf(x / taper, y, z, 10.0, 13.0, 3.0)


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
    turn = axis_rotation(math.cos(spin) * side + math.sin(spin) * front, tilt_deg)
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
    key_ring = partial(torus_sdf, major=10.0, minor=1.8)
    _paint(values, frame, centre, 14.0, _METAL_VALUE, key_ring, rotation)
    centre, _ = _resting(-30.0, 16.0, 7.0)
    _paint(values, frame, centre, 7.0, _METAL_VALUE, partial(ball_sdf, radius=5.5))
    for side in (-1.0, 1.0):
        eye = _on_body_surface(48.0, 18.0, side, 1.0)
        _paint(values, frame, eye, 5.0, _GLASS_VALUE, partial(ball_sdf, radius=3.5))
    _paint_blob(values, frame, (bx + 14.0, by + 4.0, bz - 6.0), 15.0)


def _coin_sdf(x, y, z) -> np.ndarray:
    """A coin of radius 11 lying in the local x-z plane, with a raised rim."""
    disc = cylinder_sdf(x, y, z, 10.0, 1.3)
    return np.minimum(disc, torus_sdf(x, y, z, 9.2, 1.8))


def _paint(values, frame, centre, half_extent, value, part, rotation=None) -> None:
    """Max-composite ``value`` times the soft occupancy of ``part(x, y, z) -> sdf`` at ``centre``.

    ``rotation`` (world to local, 3×3) turns the part; ``half_extent`` bounds it (design voxels).
    """
    slices, coords = frame.box(centre, half_extent)
    if rotation is not None:
        coords = rotate(coords, rotation)
    distance = part(*coords).astype(np.float32, copy=False)
    occupancy = smooth_occupancy(distance * frame.scale, EDGE_VOXELS)
    np.maximum(values[slices], value * occupancy, out=values[slices])


def _paint_blob(values, frame, centre, radius) -> None:
    """A soft, lumpy blob (a sponge) whose density falls smoothly from its core to its rim."""
    slices, (x, y, z) = frame.box(centre, radius * 1.3)
    r = np.sqrt(x * x + y * y + z * z)
    lumps = 0.12 * np.sin(0.45 * x + 1.0) * np.sin(0.4 * y + 2.0) * np.sin(0.5 * z + 0.5)
    surface = radius * (1.0 + lumps + 0.08 * np.sin(0.3 * (x + y - z)))
    profile = smooth_occupancy((r - surface) * frame.scale, 4.0 * EDGE_VOXELS)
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
    size = check_int("size", size, *_DEMO_SIZE_RANGE)
    check_grid((size, size, size), _DEMO_WORK_BYTES_PER_VOXEL)
    frame = _Frame(size)
    sdf, glaze = _ceramic_sdf(frame)
    sdf *= frame.scale
    values = smooth_occupancy(sdf, EDGE_VOXELS)
    glaze *= _GLAZE_VALUE - _SHELL_VALUE
    glaze += _SHELL_VALUE
    values *= glaze
    _contents(frame, values)
    _add_noise(values, _DEMO_SEED)
    data = np.empty(values.shape, dtype=np.uint8)
    np.rint(values, out=values)
    np.clip(values, 0.0, 255.0, out=values)
    data[...] = values[:, ::-1, :]  # built with y up; stored like a scan, first row on top
    return phantom_volume("demo", data, {"size": size, "seed": _DEMO_SEED})


def _add_noise(values: np.ndarray, seed: int) -> None:
    """Add seeded Gaussian noise inside objects; weight fades to 0 in air, keeping air exactly 0."""
    flat = values.reshape(-1)
    inside = np.flatnonzero(flat)
    noise = np.random.default_rng(seed).standard_normal(inside.size, dtype=np.float32)
    noise *= np.minimum(flat[inside], 30.0) * (_NOISE_SIGMA / 30.0)
    flat[inside] += noise
