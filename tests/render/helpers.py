"""Helpers of the render tests: small phantoms, settings builders and the two renderers."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from tests.render.reference import reference_render

from volvis.model import (
    Camera,
    ControlPoint,
    ImageSettings,
    Projection,
    RenderMode,
    RenderSettings,
    Sampling,
    TransferFunction1D,
    TransferFunction2D,
    TriangleWidget,
    Volume,
)

#: Image size of the agreement tests (W, H): small, so the reference stays fast.
IMAGE_SIZE = (32, 24)
#: One 8-bit step: the agreement bound between the engine and the reference.
ONE_LEVEL = 1.0 / 255.0


def blob_data(shape_zyx: tuple[int, int, int] = (16, 20, 24)) -> np.ndarray:
    """Smooth, asymmetric float64 phantom in [0, 1], zero on the box faces.

    An off-centre ellipsoidal shell, a dense ball and a faint slab, so every mode and every
    camera orientation sees structure and a wrong axis or sign shows.
    """
    nz, ny, nx = shape_zyx
    z, y, x = np.meshgrid(
        np.linspace(-1, 1, nz), np.linspace(-1, 1, ny), np.linspace(-1, 1, nx), indexing="ij"
    )
    radius = np.sqrt(((x + 0.1) / 0.8) ** 2 + ((y - 0.05) / 0.65) ** 2 + (z / 0.75) ** 2)
    shell = np.exp(-(((radius - 0.8) / 0.12) ** 2))
    ball = np.exp(-(((x - 0.3) ** 2 + (y + 0.25) ** 2 + (z + 0.2) ** 2) / 0.06))
    slab = 0.3 * np.exp(-(((y + 0.5 * x - 0.2) / 0.15) ** 2)) * (radius < 0.7)
    data = np.clip(0.6 * shell + ball + slab, 0.0, 1.0)
    data[[0, -1], :, :] = 0.0
    data[:, [0, -1], :] = 0.0
    data[:, :, [0, -1]] = 0.0
    return data


def blob_volume(
    dtype: str = "uint8",
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0),
    shape_zyx: tuple[int, int, int] = (16, 20, 24),
    inverted: bool = False,
) -> Volume:
    """The blob phantom scaled to a dtype's typical range (uint8 0..255, int8 −128..127,
    int16 −1000..3000).

    ``inverted`` turns it into dense matter (the maximum on the faces) with hollows, for MinIP.
    """
    unit = blob_data(shape_zyx)
    if inverted:
        unit = 1.0 - unit
    if dtype == "uint8":
        data = np.round(unit * 255.0).astype(np.uint8)
    elif dtype == "int8":
        data = np.round(unit * 255.0 - 128.0).astype(np.int8)
    elif dtype == "int16":
        data = np.round(unit * 4000.0 - 1000.0).astype(np.int16)
    else:
        data = unit.astype(dtype)
    return Volume(data, spacing=spacing, name=f"blob-{dtype}")


def random_volume(shape_zyx: tuple[int, int, int], seed: int = 7, shell: bool = False) -> Volume:
    """uint8 noise in 1..255 (exposes any off-voxel sample); ``shell`` zeroes the box faces."""
    data = np.random.default_rng(seed).integers(1, 256, size=shape_zyx).astype(np.uint8)
    if shell:
        data[[0, -1], :, :] = 0
        data[:, [0, -1], :] = 0
        data[:, :, [0, -1]] = 0
    return Volume(data, name="noise")


#: Turned so that no ray is axis-aligned.
TURNED = Camera.from_angles(azimuth_deg=35.0, elevation_deg=25.0, roll_deg=10.0, zoom=1.8)
#: The same from the opposite side.
BEHIND = Camera.from_angles(azimuth_deg=215.0, elevation_deg=-25.0, roll_deg=10.0, zoom=1.8)
#: ``TURNED`` in perspective.
PERSPECTIVE = TURNED.model_copy(update={"projection": Projection.PERSPECTIVE, "fov_deg": 35.0})

#: The identity rotation (the oracles below are written for it).
IDENTITY = (1.0, 0.0, 0.0, 0.0)


def settings_for(volume: Volume, size: tuple[int, int] = IMAGE_SIZE, **fields) -> RenderSettings:
    """``RenderSettings.for_volume`` with a small image; ``fields`` override whole sections."""
    fields.setdefault("image", ImageSettings(width=size[0], height=size[1]))
    return RenderSettings.for_volume(volume, **fields)


def voxel_camera(volume: Volume, size: tuple[int, int], **fields) -> Camera:
    """Orthographic camera whose pixel is exactly one world unit (zoom = D / min(W, H)).

    Without a ``rotation`` it is the identity: looking down −z with world +y up, so image row 0
    is the largest y.
    """
    fields.setdefault("rotation", IDENTITY)
    return Camera(zoom=volume.diagonal / min(size), **fields)


def voxel_settings(volume: Volume, size: tuple[int, int], camera: Camera | None = None, **fields):
    """Settings where one pixel is one voxel along the camera axes, early termination off."""
    fields.setdefault("sampling", Sampling(early_termination=1.0))
    return settings_for(volume, size=size, camera=camera or voxel_camera(volume, size), **fields)


def constant_tf(alpha: float, colour=(1.0, 1.0, 1.0)) -> TransferFunction1D:
    """A 1-D TF with one control point: the same colour and opacity for every value."""
    r, g, b = colour
    return TransferFunction1D(points=(ControlPoint(value=0.0, r=r, g=g, b=b, a=alpha),))


@dataclass(frozen=True)
class Renderer:
    """One implementation under test and the tolerances it is held to.

    Attributes
    ----------
    name
        ``"reference"`` or ``"engine"``.
    render
        ``render(volume, settings, interactive=False) -> float64 (H, W, 3)``.
    exact_atol
        Bound where the answer is exact (samples at voxel centres, grey levels).
    tf_atol
        Bound where a transfer function is involved (the engine bakes a lookup table).
    """

    name: str
    render: Callable[..., np.ndarray]
    exact_atol: float
    tf_atol: float


def engine_image(volume: Volume, settings: RenderSettings, interactive: bool = False):
    """The engine's image as float64 ``(H, W, 3)``, read at full resolution (level 0: the
    reference has no coarser levels of detail; ``test_levels.py`` checks those)."""
    import volvis.render  # here, so a broken engine fails its tests, not the reference's

    result = volvis.render.render(volume, settings, interactive=interactive, level=0)
    return np.asarray(result.image, dtype=np.float64)


REFERENCE = Renderer("reference", reference_render, exact_atol=1e-9, tf_atol=1e-9)
ENGINE = Renderer("engine", engine_image, exact_atol=2e-6, tf_atol=ONE_LEVEL)


def turned_composite(
    volume: Volume, size: int, tf1d: TransferFunction1D, sampling: Sampling
) -> np.ndarray:
    """The engine's compositing frame of ``volume`` seen ``TURNED``, ``size`` pixels square."""
    settings = settings_for(
        volume, (size, size), mode=RenderMode.COMPOSITE, camera=TURNED, tf1d=tf1d, sampling=sampling
    )
    return engine_image(volume, settings)


def glass_tf(volume: Volume) -> TransferFunction1D:
    """Semi-transparent colour ramp over the volume's range (so many samples contribute)."""
    low, high = volume.value_range
    span = high - low
    return TransferFunction1D(
        points=(
            ControlPoint(value=low + 0.15 * span, r=0.1, g=0.2, b=0.9, a=0.0),
            ControlPoint(value=low + 0.45 * span, r=0.9, g=0.5, b=0.1, a=0.15),
            ControlPoint(value=low + 0.9 * span, r=1.0, g=1.0, b=0.8, a=0.6),
        )
    )


def thin_bands(volume) -> TransferFunction1D:
    """Two narrow bands (4 % and 3 % of the range wide) of opacity 0.5 and 0.9: what a point
    sample at a coarse step steps over."""
    low, high = volume.value_range
    span = high - low

    def band(centre: float, width: float, alpha: float, rgb) -> tuple[ControlPoint, ...]:
        r, g, b = rgb
        return tuple(
            ControlPoint(value=low + (centre + dx) * span, r=r, g=g, b=b, a=a)
            for dx, a in ((-width / 2, 0.0), (0.0, alpha), (width / 2, 0.0))
        )

    return TransferFunction1D(
        points=band(0.35, 0.04, 0.5, (0.2, 0.5, 1.0)) + band(0.75, 0.03, 0.9, (1.0, 0.6, 0.2))
    )


def two_widgets(volume: Volume) -> TransferFunction2D:
    """Two triangle widgets: a broad template-like one and a narrow one with a g_min cut."""
    low, high = volume.value_range
    g_max = volume.max_gradient
    span = high - low
    return TransferFunction2D(
        widgets=(
            TriangleWidget.template(high, g_max, intensity=low + 0.5 * span, radius=0.25 * span),
            TriangleWidget(
                intensity=low + 0.85 * span,
                radius=0.2 * span,
                opacity=0.6,
                color=(0.9, 0.3, 0.2),
                g_base=0.05 * g_max,
                g_min=0.15 * g_max,
                g_max=0.8 * g_max,
            ),
        )
    )


def describe_disagreement(error: np.ndarray, image: np.ndarray, expected: np.ndarray) -> str:
    """Where and how badly two images disagree, for the assertion message."""
    row, col, channel = np.unravel_index(np.argmax(error), error.shape)
    beyond = np.count_nonzero(error.max(axis=2) > ONE_LEVEL)
    return (
        f"max error {error.max():.5f} ({error.max() * 255:.2f} levels) at row {row}, col {col}, "
        f"channel {channel}: engine {image[row, col, channel]:.5f}, "
        f"reference {expected[row, col, channel]:.5f}; {beyond} pixels beyond 1/255"
    )
