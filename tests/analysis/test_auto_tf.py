"""Materials and automatic transfer functions from a volume's histograms (volvis.analysis)."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.analysis.auto_tf import SURFACE_COLOUR, SURFACE_OPACITY, auto_tf1d, auto_tf2d
from volvis.analysis.histograms import joint_histogram
from volvis.analysis.materials import find_materials, split_background, volume_materials
from volvis.data import nested_shells, sphere
from volvis.data.demo import demo_volume
from volvis.model import Volume


def _three_peaks() -> tuple[np.ndarray, np.ndarray]:
    values = np.arange(256)
    counts = (
        1e6 * np.exp(-0.5 * (values / 4.0) ** 2)
        + 1e4 * np.exp(-0.5 * ((values - 100) / 8.0) ** 2)
        + 1e3 * np.exp(-0.5 * ((values - 200) / 6.0) ** 2)
        + 5
    )
    return counts.astype(np.int64), np.arange(257) - 0.5


def test_materials_are_the_prominent_peaks_with_valleys_between():
    counts, edges = _three_peaks()
    materials = find_materials(counts, edges)
    assert [m.value for m in materials] == pytest.approx([0, 100, 200], abs=2)
    assert materials[0].low == -0.5 and materials[-1].high == 255.5
    assert 20 < materials[0].high < 95 and 110 < materials[1].high < 190
    assert sum(m.voxels for m in materials) == counts.sum()
    background, rest = split_background(materials, counts)
    assert background is materials[0] and rest == materials[1:]


def test_the_1d_tf_puts_a_tent_on_each_material_and_hides_the_background():
    volume = nested_shells(
        48, radius_fractions=(0.15, 0.3, 0.45), values=(250, 170, 90), soft=False
    )
    tf = auto_tf1d(volume)
    rgba = tf.evaluate(np.array([0.0, 90.0, 170.0, 250.0, 130.0]))
    air, outer, middle, inner, between = rgba
    assert air[3] == 0.0 and between[3] == 0.0
    assert 0 < outer[3] < middle[3] < inner[3], "denser materials are more opaque"
    assert tuple(inner[:3]) == (1.0, 1.0, 1.0), "the densest material is white"
    assert outer[3] == pytest.approx(SURFACE_OPACITY, abs=0.01), (
        "the main material reads as a surface"
    )
    assert tuple(outer[:3]) == pytest.approx(SURFACE_COLOUR)


def test_the_demo_shell_is_a_light_surface_with_its_coins_inside():
    volume = demo_volume()
    shell, coin = auto_tf1d(volume).evaluate(np.array([120.0, 180.0]))
    assert shell[3] == pytest.approx(SURFACE_OPACITY, abs=0.02) and coin[3] > shell[3]
    assert min(shell[:3]) > 0.7, "ivory, not the dim red the palette's rank gave"


def _noisy_sphere() -> Volume:
    clean = sphere(40, radius_fraction=0.35, value=200, soft=True)
    noise = np.random.default_rng(7).normal(0.0, 4.0, clean.data.shape)
    return Volume((clean.data + noise).astype(np.float32))


def test_materials_come_from_flat_voxels_not_from_boundaries():
    volume = _noisy_sphere()
    counts, edges = volume.histogram()
    assert len(find_materials(counts, edges)) > 2, "boundary values add spurious peaks"
    materials = volume_materials(volume)
    assert [m.value for m in materials] == pytest.approx([0, 200], abs=3)


def test_the_2d_tf_widget_sits_on_the_boundary_arch():
    volume = _noisy_sphere()
    tf = auto_tf2d(volume)
    assert len(tf.widgets) == 1
    widget = tf.widgets[0]
    assert 60 < widget.intensity < 140, "near the middle between air (0) and the ball (200)"
    magnitude = volume.gradient()[..., 3]
    assert widget.g_min < widget.g_max <= magnitude.max() + 1e-6
    values = volume.data.astype(float)
    boundary = (values > 80) & (values < 120)
    inside = np.abs(values - 200) < 10
    assert widget.opacity_at(values[boundary], magnitude[boundary]).mean() > 0.1
    assert widget.opacity_at(values[inside], magnitude[inside]).mean() < 0.01


def test_the_joint_histogram_counts_every_voxel_once():
    volume = sphere(24)
    joint = joint_histogram(volume, value_bins=64, gradient_bins=32)
    assert joint.counts.shape == (32, 64)
    assert joint.counts.sum() == volume.data.size
    assert joint.counts[0].sum() > joint.counts[-1].sum(), "most voxels lie in flat regions"


def test_a_volume_with_one_class_falls_back_to_the_template():
    rng = np.random.default_rng(4)
    volume = Volume(rng.normal(100.0, 1.0, (16, 16, 16)).astype(np.float32))
    tf2d = auto_tf2d(volume)
    assert len(tf2d.widgets) >= 1
    assert auto_tf1d(volume).evaluate(np.array([volume.value_range[1]]))[0, 3] > 0
