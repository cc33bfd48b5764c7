"""The synthetic volumes: analytic phantoms exact, the demo scan deterministic and rich."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.data import (
    PHANTOMS,
    demo_volume,
    make_phantom,
    marschner_lobb,
    nested_shells,
    ramp,
    sphere,
)
from volvis.model import Volume

#: Value an iso surface at the demo's outer boundary would use (between air and shell).
SURFACE_ISO = 60.0


@pytest.fixture(scope="module")
def demo() -> Volume:
    return demo_volume()


def _band_peak(counts: np.ndarray, low: int, high: int) -> tuple[int, int]:
    """Value and count of the fullest histogram bin in ``[low, high]`` (one bin per value)."""
    index = low + int(np.argmax(counts[low : high + 1]))
    return index, int(counts[index])


def _air_runs(profile: np.ndarray) -> list[int]:
    """Lengths of the runs of exact zeros strictly between the first and last ceramic voxel."""
    solid = np.flatnonzero(profile >= 100)
    inside = profile[solid[0] : solid[-1] + 1] == 0
    edges = np.diff(np.concatenate(([0], inside.astype(np.int8), [0])))
    return list(np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1))


# --------------------------------------------------------------------------- every phantom


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_every_phantom_is_a_deterministic_volume_with_phantom_metadata(name):
    first, second = make_phantom(name), make_phantom(name)
    assert isinstance(first, Volume)
    assert first.sha256 == second.sha256
    assert first.metadata["format"] == "phantom"
    assert first.metadata["phantom"] == name
    assert first.name
    assert first.value_range[1] > first.value_range[0]


def test_make_phantom_passes_parameters_and_accepts_hyphens():
    volume = make_phantom("marschner-lobb", n=21, alpha=0.5)
    assert volume.shape_xyz == (21, 21, 21)
    assert volume.metadata["alpha"] == 0.5


def test_make_phantom_unknown_name_lists_the_known_ones():
    with pytest.raises(ValueError, match="unknown phantom 'teapot'") as error:
        make_phantom("teapot")
    for name in PHANTOMS:
        assert name in str(error.value)


def test_make_phantom_unknown_parameter_lists_the_accepted_ones():
    with pytest.raises(ValueError, match=r"no parameter radius.*accepted: n, radius_fraction"):
        make_phantom("sphere", radius=3)


@pytest.mark.parametrize(
    ("builder", "params", "message"),
    [
        (sphere, {"n": 1}, "n must be in"),
        (sphere, {"n": 8.5}, "n must be an integer"),
        (sphere, {"radius_fraction": 0.0}, "radius_fraction"),
        (sphere, {"value": 300}, "does not fit uint8"),
        (sphere, {"dtype": "complex64"}, "not supported"),
        (sphere, {"dtype": "no-such-type"}, "not a NumPy dtype"),
        (nested_shells, {"radius_fractions": (0.3, 0.2), "values": (1, 2)}, "overlap"),
        (nested_shells, {"radius_fractions": (0.2, 0.4), "values": (1,)}, "same non-zero length"),
        (ramp, {"axis": "w"}, "axis must be"),
        (ramp, {"shape_xyz": (300, 2, 2), "dtype": "uint8"}, "largest index 299 does not fit"),
        (ramp, {"shape_xyz": (4, 4)}, "three entries"),
        (ramp, {"shape_xyz": 16}, "must be a sequence"),
        (nested_shells, {"values": "abc"}, "must be a sequence"),
        (marschner_lobb, {"f_m": 0.0}, "f_m"),
        (marschner_lobb, {"alpha": float("nan")}, "alpha"),
        (demo_volume, {"size": 16}, "size must be in"),
        (sphere, {"n": 10**9}, r"n must be in \[2, 512\], got 1000000000"),
        (sphere, {"n": -1}, r"n must be in \[2, 512\], got -1"),
        (sphere, {"n": 1.5}, "n must be an integer, got 1.5"),
        (sphere, {"n": True}, "n must be an integer, got True"),
        (marschner_lobb, {"n": 1e999}, "n must be an integer, got inf"),
        (ramp, {"shape_xyz": (4096, 4096, 4096)}, "4096×4096×4096 voxels is too large"),
    ],
)
def test_invalid_parameters_raise_clear_value_errors(builder, params, message):
    with pytest.raises(ValueError, match=message):
        builder(**params)


@pytest.mark.parametrize("name", sorted(PHANTOMS))
def test_a_phantom_beyond_the_free_memory_is_refused_before_it_is_built(name, monkeypatch):
    monkeypatch.setattr("volvis.data.parameters.usable_memory_bytes", lambda: 1000)
    with pytest.raises(ValueError, match=r"bytes to build, more than the 1,000 bytes of memory"):
        make_phantom(name)


# --------------------------------------------------------------------------- analytic phantoms


@pytest.mark.parametrize("axis", ["x", "y", "z"])
@pytest.mark.parametrize("dtype", ["float32", "uint8", "int16"])
def test_ramp_value_is_the_index_along_its_axis(axis, dtype):
    volume = ramp((16, 12, 8), axis=axis, dtype=dtype)
    assert volume.shape_xyz == (16, 12, 8)
    assert volume.data.shape == (8, 12, 16)
    assert volume.data.dtype == np.dtype(dtype)
    k, j, i = np.indices(volume.data.shape)
    expected = {"x": i, "y": j, "z": k}[axis]
    np.testing.assert_array_equal(volume.data, expected)


def test_sphere_is_symmetric_under_flips_and_axis_permutations():
    data = sphere(n=21, radius_fraction=0.3).data
    for axis in range(3):
        np.testing.assert_array_equal(data, np.flip(data, axis=axis))
    for order in [(1, 0, 2), (2, 1, 0), (0, 2, 1), (1, 2, 0)]:
        np.testing.assert_array_equal(data, data.transpose(order))


def test_sphere_has_its_value_inside_zero_outside_and_a_soft_edge():
    soft = sphere(n=32, radius_fraction=0.35, value=200)
    assert soft.data.dtype == np.uint8
    assert soft.data[16, 16, 16] == 200
    assert soft.data[0, 0, 0] == 0
    assert soft.data[16, 16, 1] == 0  # 15.5 voxels from the centre, radius 11.2
    assert np.any((soft.data > 0) & (soft.data < 200))
    hard = sphere(n=32, radius_fraction=0.35, value=200, soft=False, dtype="float32")
    assert set(np.unique(hard.data)) == {0.0, 200.0}
    centre = (32 - 1) / 2
    k, j, i = np.indices(hard.data.shape)
    inside = (i - centre) ** 2 + (j - centre) ** 2 + (k - centre) ** 2 <= (0.35 * 32) ** 2
    np.testing.assert_array_equal(hard.data == 200, inside)


def test_nested_shells_have_their_values_at_their_radii_and_air_between():
    volume = nested_shells(
        n=48, radius_fractions=(0.15, 0.3, 0.45), values=(250, 170, 90), thickness_voxels=3.0
    )
    profile = volume.data[24, 24, 24:].astype(int)  # along +x from next to the centre (23.5)
    radius = np.arange(24, 48) - 23.5
    for outer, value in [(7.2, 250), (14.4, 170), (21.6, 90)]:
        middle = np.argmin(np.abs(radius - (outer - 1.5)))
        assert profile[middle] == pytest.approx(value, abs=value * 0.25)
    assert profile[0] == 0  # inside the innermost shell
    assert profile[np.argmin(np.abs(radius - 10.0))] == 0  # between the first two shells
    assert profile[np.argmin(np.abs(radius - 17.5))] == 0  # between the outer two


def test_marschner_lobb_range_geometry_and_known_values():
    volume = marschner_lobb(n=41, alpha=0.25, f_m=6.0)
    data = volume.data
    assert data.dtype == np.float32
    assert data.shape == (41, 41, 41)
    assert volume.spacing == pytest.approx((0.05, 0.05, 0.05))
    assert volume.origin == (-1.0, -1.0, -1.0)
    assert data.min() >= 0.0
    assert data.max() <= 1.0
    # Centre (0, 0, 0): rho_r(0) = cos(12 pi) = 1, so rho = (1 + 2 alpha) / (2 (1 + alpha)) = 0.6.
    assert data[20, 20, 20] == pytest.approx(0.6, abs=1e-6)
    # Top (0, 0, 1): sin(pi / 2) = 1, so rho = 2 alpha / (2 (1 + alpha)) = 0.2.
    assert data[40, 20, 20] == pytest.approx(0.2, abs=1e-6)
    # Corner (-1, -1, -1): r = sqrt(2), rho = (2 + alpha (1 + cos(12 pi cos(pi / sqrt 2)))) / 2.5
    corner = (2.0 + 0.25 * (1.0 + np.cos(12.0 * np.pi * np.cos(np.pi * np.sqrt(2.0) / 2.0)))) / 2.5
    assert data[0, 0, 0] == pytest.approx(corner, abs=1e-6)


# --------------------------------------------------------------------------- the demo scan


def test_demo_shape_dtype_spacing_and_determinism(demo):
    assert demo.data.shape == (160, 160, 160)
    assert demo.data.dtype == np.uint8
    assert demo.spacing == (1.0, 1.0, 1.0)
    assert demo.metadata["phantom"] == "demo"
    assert demo_volume().sha256 == demo.sha256


def test_demo_size_scales_the_scan(demo):
    small = demo_volume(96)
    assert small.data.shape == (96, 96, 96)
    assert small.sha256 != demo.sha256
    assert np.count_nonzero(small.data == 0) / small.data.size == pytest.approx(
        np.count_nonzero(demo.data == 0) / demo.data.size, abs=0.02
    )


def test_demo_is_surrounded_by_exact_air(demo):
    data = demo.data
    for face in (data[0], data[-1], data[:, 0], data[:, -1], data[:, :, 0], data[:, :, -1]):
        assert not face.any()
    assert 0.8 < np.count_nonzero(data == 0) / data.size < 0.97


def test_demo_histogram_has_distinct_bands_for_sponge_shell_coins_and_metal(demo):
    counts, _ = demo.histogram()
    assert len(counts) == 256  # one bin per uint8 value
    sponge, shell, coins, metal = (
        _band_peak(counts, 35, 60),
        _band_peak(counts, 110, 130),
        _band_peak(counts, 170, 190),
        _band_peak(counts, 240, 255),
    )
    assert counts[110:131].sum() > 0.02 * demo.data.size  # the shell is the main material
    assert counts[170:191].sum() > 1000  # coins
    assert counts[240:256].sum() > 300  # metal
    # Between every two neighbouring bands the histogram falls well below both peaks.
    for (low_value, low_count), (high_value, high_count) in [
        (sponge, shell),
        (shell, coins),
        (coins, metal),
    ]:
        valley = counts[low_value + 5 : high_value - 4].min()
        assert valley < 0.5 * min(low_count, high_count)
    assert counts[200:235].sum() < 0.05 * counts[110:131].sum()


def test_demo_boundaries_are_soft_not_binary(demo):
    data = demo.data
    transition = np.count_nonzero((data > 10) & (data < 100))
    shell = np.count_nonzero((data >= 110) & (data <= 130))
    assert transition > 0.2 * shell


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_demo_rays_through_the_centre_cross_air_inside_the_shell(demo, axis):
    index = [80, 80, 80]
    index[axis] = slice(None)
    profile = demo.data[tuple(index)]
    assert max(_air_runs(profile)) >= 20


def test_demo_shell_outer_surface_has_relief_of_at_least_one_voxel(demo):
    # A cross-section of the body through a ring of embossed dots, clear of legs, ears, slot
    # and ridges.
    section = demo.data[:, :, 82].astype(np.float64)
    zs, ys = np.nonzero(section >= SURFACE_ISO)
    centre_z, centre_y = (zs.min() + zs.max()) / 2.0, (ys.min() + ys.max()) / 2.0
    angles = np.linspace(0.0, 2.0 * np.pi, 720, endpoint=False)
    radii = np.arange(70.0, 20.0, -0.25)
    z = centre_z + np.cos(angles)[:, None] * radii[None, :]
    y = centre_y + np.sin(angles)[:, None] * radii[None, :]
    z0, y0 = np.floor(z).astype(int), np.floor(y).astype(int)
    fz, fy = z - z0, y - y0
    values = (
        section[z0, y0] * (1 - fz) * (1 - fy)
        + section[z0 + 1, y0] * fz * (1 - fy)
        + section[z0, y0 + 1] * (1 - fz) * fy
        + section[z0 + 1, y0 + 1] * fz * fy
    )
    outer_radius = radii[np.argmax(values >= SURFACE_ISO, axis=1)]
    # Remove the smooth body shape (a 30° moving average) and keep the embossed relief.
    window = 60
    padded = np.concatenate((outer_radius[-window:], outer_radius, outer_radius[:window]))
    smooth = np.convolve(padded, np.ones(2 * window + 1) / (2 * window + 1), mode="same")
    relief = outer_radius - smooth[window:-window]
    assert relief.max() - relief.min() >= 1.0
