"""The engine agrees with the float64 reference renderer within one 8-bit level per channel.

Every mode, with shading (one- and two-sided), perspective, rotated and panned cameras,
anisotropic spacing, several dtypes, step sizes, early termination and interactive frames.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest
from tests.render.helpers import (
    ONE_LEVEL,
    PERSPECTIVE,
    TURNED,
    blob_volume,
    describe_disagreement,
    engine_image,
    glass_tf,
    random_volume,
    settings_for,
    thin_bands,
    two_widgets,
)
from tests.render.reference import reference_render

from volvis.model import (
    GreyWindow,
    ImageSettings,
    IsoSurface,
    RenderMode,
    Sampling,
    Shading,
    SlicerSettings,
    Volume,
)
from volvis.model.settings import Clip, ClipPlane

ANISOTROPIC = (1.0, 1.5, 2.5)


@dataclass(frozen=True)
class Case:
    """One agreement case: a phantom and section overrides of ``RenderSettings.for_volume``."""

    mode: RenderMode
    dtype: str = "uint8"
    spacing: tuple[float, float, float] = (1.0, 1.0, 1.0)
    sections: dict = field(default_factory=dict)
    interactive: bool = False
    inverted: bool = False

    def volume(self) -> Volume:
        """The blob phantom of this case."""
        return blob_volume(self.dtype, self.spacing, inverted=self.inverted)


SHADED = Shading(enabled=True)
JITTER_2 = Sampling(step_voxels=2.0, jitter=True)
PRE_2 = Sampling(step_voxels=2.0, pre_integrated=True)
TWO_SIDED = Shading(enabled=True, two_sided=True, shininess=30.0)
CASES = {
    "slicer": Case(RenderMode.SLICER, sections={"camera": TURNED}),
    "slicer-offset-tf-perspective": Case(
        RenderMode.SLICER,
        sections={
            "camera": PERSPECTIVE,
            "slicer": SlicerSettings(offset=2.5, use_tf=True),
            "image": ImageSettings(width=32, height=24, background=(0.1, 0.2, 0.3)),
        },
    ),
    "slicer-int16-window": Case(
        RenderMode.SLICER,
        "int16",
        sections={"camera": TURNED, "window": GreyWindow(low=-500.0, high=2500.0)},
    ),
    "mip": Case(RenderMode.MIP, sections={"camera": TURNED}),
    "mip-perspective-anisotropic": Case(
        RenderMode.MIP, spacing=ANISOTROPIC, sections={"camera": PERSPECTIVE}
    ),
    "mip-float32-step-1.7": Case(
        RenderMode.MIP,
        "float32",
        sections={"camera": TURNED, "sampling": Sampling(step_voxels=1.7)},
    ),
    "mip-int8": Case(RenderMode.MIP, "int8", sections={"camera": TURNED}),
    "minip": Case(RenderMode.MINIP, sections={"camera": TURNED}, inverted=True),
    "minip-int16-perspective": Case(
        RenderMode.MINIP, "int16", sections={"camera": PERSPECTIVE}, inverted=True
    ),
    "average": Case(RenderMode.AVERAGE, sections={"camera": TURNED}),
    "average-anisotropic-panned": Case(
        RenderMode.AVERAGE,
        spacing=ANISOTROPIC,
        sections={"camera": TURNED.model_copy(update={"pan": (3.0, -2.0), "zoom": 2.0})},
    ),
    "composite": Case(RenderMode.COMPOSITE, sections={"camera": TURNED}),
    "composite-glass-no-termination": Case(
        RenderMode.COMPOSITE,
        sections={"camera": TURNED, "sampling": Sampling(early_termination=1.0), "tf1d": "glass"},
    ),
    "composite-shaded": Case(RenderMode.COMPOSITE, sections={"camera": TURNED, "shading": SHADED}),
    "composite-shaded-int8": Case(
        RenderMode.COMPOSITE, "int8", sections={"camera": TURNED, "shading": SHADED}
    ),
    "composite-shaded-two-sided-perspective": Case(
        RenderMode.COMPOSITE,
        sections={"camera": PERSPECTIVE, "shading": TWO_SIDED, "tf1d": "glass"},
    ),
    "composite-shaded-anisotropic-int16": Case(
        RenderMode.COMPOSITE,
        "int16",
        ANISOTROPIC,
        sections={"camera": TURNED, "shading": SHADED, "tf1d": "glass"},
    ),
    "composite-float32-step-0.5-background": Case(
        RenderMode.COMPOSITE,
        "float32",
        sections={
            "camera": TURNED,
            "sampling": Sampling(step_voxels=0.5),
            "tf1d": "glass",
            "image": ImageSettings(width=32, height=24, background=(0.3, 0.3, 0.5)),
        },
    ),
    "tf2d": Case(RenderMode.TF2D, sections={"camera": TURNED}),
    "tf2d-two-widgets-shaded": Case(
        RenderMode.TF2D, sections={"camera": TURNED, "shading": SHADED, "tf2d": "two"}
    ),
    "tf2d-two-widgets-anisotropic-perspective-float32": Case(
        RenderMode.TF2D,
        "float32",
        ANISOTROPIC,
        sections={"camera": PERSPECTIVE, "shading": TWO_SIDED, "tf2d": "two"},
    ),
    "isosurface": Case(RenderMode.ISOSURFACE, sections={"camera": TURNED}),
    "isosurface-perspective-anisotropic-int16": Case(
        RenderMode.ISOSURFACE,
        "int16",
        ANISOTROPIC,
        sections={"camera": PERSPECTIVE, "isosurface": "low"},
    ),
    "isosurface-two-sided-step-0.6": Case(
        RenderMode.ISOSURFACE,
        "float32",
        sections={
            "camera": TURNED,
            "shading": TWO_SIDED,
            "sampling": Sampling(step_voxels=0.6),
            "isosurface": "low",
        },
    ),
    "interactive-composite-shaded": Case(
        RenderMode.COMPOSITE, sections={"camera": TURNED, "shading": SHADED}, interactive=True
    ),
    "interactive-mip-k4": Case(
        RenderMode.MIP,
        sections={"camera": TURNED, "sampling": Sampling(interactive_factor=4)},
        interactive=True,
    ),
    "jitter-composite-shaded-step-2": Case(
        RenderMode.COMPOSITE,
        sections={"camera": TURNED, "shading": SHADED, "sampling": JITTER_2},
    ),
    "jitter-composite-glass-perspective-anisotropic": Case(
        RenderMode.COMPOSITE,
        spacing=ANISOTROPIC,
        sections={"camera": PERSPECTIVE, "sampling": JITTER_2, "tf1d": "glass"},
    ),
    "jitter-tf2d-shaded": Case(
        RenderMode.TF2D, sections={"camera": TURNED, "shading": SHADED, "sampling": JITTER_2}
    ),
    "jitter-isosurface-int16": Case(
        RenderMode.ISOSURFACE, "int16", sections={"camera": TURNED, "sampling": JITTER_2}
    ),
    "jitter-mip-perspective": Case(
        RenderMode.MIP, sections={"camera": PERSPECTIVE, "sampling": JITTER_2}
    ),
    "jitter-interactive-composite-k3": Case(
        RenderMode.COMPOSITE, sections={"camera": TURNED, "sampling": JITTER_2}, interactive=True
    ),
    "pre-integrated-composite-step-2": Case(
        RenderMode.COMPOSITE, sections={"camera": TURNED, "sampling": PRE_2}
    ),
    "pre-integrated-glass-shaded-no-termination-step-3": Case(
        RenderMode.COMPOSITE,
        sections={
            "camera": TURNED,
            "shading": SHADED,
            "tf1d": "glass",
            "sampling": Sampling(step_voxels=3.0, pre_integrated=True, early_termination=1.0),
        },
    ),
    "pre-integrated-glass-perspective-anisotropic-int16": Case(
        RenderMode.COMPOSITE,
        "int16",
        ANISOTROPIC,
        sections={"camera": PERSPECTIVE, "sampling": PRE_2, "tf1d": "glass"},
    ),
    "pre-integrated-glass-float32-step-0.7-jitter": Case(
        RenderMode.COMPOSITE,
        "float32",
        sections={
            "camera": TURNED,
            "tf1d": "glass",
            "sampling": Sampling(step_voxels=0.7, pre_integrated=True, jitter=True),
        },
    ),
    "pre-integrated-interactive-composite-shaded-k3": Case(
        RenderMode.COMPOSITE,
        sections={"camera": TURNED, "shading": SHADED, "sampling": PRE_2},
        interactive=True,
    ),
    "pre-integrated-shaded-crop-box-and-plane-perspective": Case(
        RenderMode.COMPOSITE,
        sections={
            "camera": PERSPECTIVE,
            "shading": SHADED,
            "sampling": Sampling(step_voxels=1.5, pre_integrated=True),
            "clip": "cut",
        },
    ),
    "pre-integrated-thin-bands-shaded-perspective-step-3": Case(
        RenderMode.COMPOSITE,
        sections={
            "camera": PERSPECTIVE,
            "shading": SHADED,
            "tf1d": "bands",
            "sampling": Sampling(step_voxels=3.0, pre_integrated=True),
        },
    ),
    "pre-integrated-is-ignored-by-tf2d": Case(
        RenderMode.TF2D, sections={"camera": TURNED, "sampling": PRE_2}
    ),
}


def resolve_sections(volume: Volume, sections: dict) -> dict:
    """Replace the named TF / iso placeholders by sections built for ``volume``."""
    named = {
        "glass": lambda: glass_tf(volume),
        "two": lambda: two_widgets(volume),
        "low": lambda: IsoSurface(value=float(np.mean(volume.value_range) * 0.6)),
        "cut": lambda: CLIP,
        "bands": lambda: thin_bands(volume),
    }
    return {
        key: named[value]() if isinstance(value, str) else value for key, value in sections.items()
    }


@pytest.mark.parametrize("name", list(CASES))
def test_engine_agrees_with_reference(engine, name):
    case = CASES[name]
    volume = case.volume()
    settings = settings_for(volume, mode=case.mode, **resolve_sections(volume, case.sections))
    expected = reference_render(volume, settings, interactive=case.interactive)
    image = engine_image(volume, settings, interactive=case.interactive)
    assert image.shape == expected.shape
    assert np.ptp(expected) > 0.1, "the case must show structure"
    error = np.abs(image - expected)
    assert error.max() <= ONE_LEVEL + 1e-6, describe_disagreement(error, image, expected)


def test_every_mode_has_an_agreement_case():
    assert {case.mode for case in CASES.values()} == set(RenderMode)


@pytest.mark.parametrize("mode", [RenderMode.MIP, RenderMode.COMPOSITE, RenderMode.TF2D])
def test_engine_agrees_on_a_single_slice_seen_obliquely(engine, mode):
    volume = random_volume((1, 20, 24))
    settings = settings_for(volume, mode=mode, camera=TURNED)
    expected = reference_render(volume, settings)
    image = engine_image(volume, settings)
    assert np.ptp(expected) > 0.1, "the case must show structure"
    error = np.abs(image - expected)
    assert error.max() <= ONE_LEVEL + 1e-6, describe_disagreement(error, image, expected)


#: A crop box and an oblique plane through the blob (16 × 20 × 24 voxels, x fastest).
CLIP = Clip(
    box=((2.0, 3.0, 1.0), (20.0, 17.0, 13.0)),
    planes=(ClipPlane(point_xyz=(12.0, 10.0, 8.0), normal_xyz=(1.0, -0.5, 0.8)),),
)


@pytest.mark.parametrize("mode", list(RenderMode), ids=str)
@pytest.mark.parametrize("camera", [TURNED, PERSPECTIVE], ids=["turned", "perspective"])
def test_engine_agrees_with_reference_inside_a_crop_box_and_a_plane(engine, mode, camera):
    volume = blob_volume("uint8", inverted=mode is RenderMode.MINIP)
    shading = SHADED if mode in (RenderMode.COMPOSITE, RenderMode.TF2D) else Shading()
    settings = settings_for(volume, mode=mode, camera=camera, shading=shading, clip=CLIP)
    expected = reference_render(volume, settings)
    whole = reference_render(volume, settings.model_copy(update={"clip": Clip()}))
    assert np.abs(expected - whole).max() > 0.05, "the clip must cut something away"
    image = engine_image(volume, settings)
    error = np.abs(image - expected)
    assert error.max() <= ONE_LEVEL + 1e-6, describe_disagreement(error, image, expected)
