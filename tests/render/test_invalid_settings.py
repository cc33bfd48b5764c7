"""Invalid render settings are refused with a pydantic error that names the field."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from volvis.model import ImageSettings, RenderSettings, Sampling, TransferFunction1D, TriangleWidget


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: Sampling(step_voxels=-1), "step_voxels"),
        (lambda: Sampling(step_voxels=0), "step_voxels"),
        (lambda: TransferFunction1D(points=()), "points"),
        (lambda: TriangleWidget(intensity=1.0, radius=1.0, g_min=5.0, g_max=3.0), "g_min"),
        (lambda: ImageSettings(width=0), "width"),
        (lambda: ImageSettings(height=0), "height"),
        (lambda: Sampling(interactive_factor=0), "interactive_factor"),
    ],
    ids=[
        "negative-step",
        "zero-step",
        "empty-tf",
        "g_min-above-g_max",
        "zero-width",
        "zero-height",
        "zero-k",
    ],
)
def test_invalid_section_names_the_field(build, field):
    with pytest.raises(ValidationError) as error:
        build()
    assert field in str(error.value)


@pytest.mark.parametrize(
    ("document", "location"),
    [
        ({"sampling": {"step_voxels": -1}}, "sampling.step_voxels"),
        ({"image": {"width": 0, "height": 32}}, "image.width"),
        ({"tf1d": {"points": []}}, "tf1d.points"),
        ({"sampling": {"step": 1.0}}, "sampling.step"),
    ],
    ids=["negative-step", "zero-width", "empty-tf", "unknown-field"],
)
def test_invalid_scene_document_names_the_dotted_location(document, location):
    with pytest.raises(ValidationError) as error:
        RenderSettings.model_validate(document)
    locations = {".".join(str(part) for part in e["loc"]) for e in error.value.errors()}
    assert location in locations
