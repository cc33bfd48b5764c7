"""What an exploration found: each technique's image and timing, and the volume's histograms.

:mod:`volvis.report.explore` makes an :class:`Exploration` (the techniques are those of the
specification's Table 4.1); :mod:`volvis.report.page` shows it.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field

import numpy as np

from volvis.analysis.histograms import JointHistogram
from volvis.analysis.materials import Material
from volvis.model.scene import Scene


@dataclass(frozen=True)
class Technique:
    """One row of the specification's Table 4.1 and how its image is made.

    Attributes
    ----------
    key
        File-name friendly name (``mip``).
    title
        Name in the report.
    description
        What the image shows, one sentence.
    ratings
        The specification's ratings (visibility of surface, distinguishable items, showing
        bigger picture, responsiveness, view control); None where the table has no row.
    """

    key: str
    title: str
    description: str
    ratings: tuple[str, str, str, str, str] | None


#: The techniques in the order of the specification (its Table 4.1 calls the slicer "Scanner").
TECHNIQUES: tuple[Technique, ...] = (
    Technique(
        "slicer",
        "Slicer",
        "The view-aligned plane through the volume centre, grey by value.",
        ("Low", "Medium", "Low", "High", "Low"),
    ),
    Technique(
        "mip",
        "MIP",
        "Maximum intensity along each ray: the densest parts, seen through everything.",
        ("Low", "High", "Medium", "Medium/high", "Medium/high"),
    ),
    Technique(
        "composite",
        "Compositing",
        "Front-to-back compositing through the automatic 1-D TF (one tent per histogram peak).",
        ("Medium/high", "High", "High", "Low/medium", "High"),
    ),
    Technique(
        "tf2d",
        "2-D transfer function",
        "Levoy's 2-D TF with triangle widgets on the arches of the 2-D histogram, unshaded.",
        ("High", "Medium/high", "High", "Low", "Medium/high"),
    ),
    Technique(
        "tf2d_shaded",
        "2-D transfer function, Phong shaded",
        "The same widgets with Phong shading (light at the eye).",
        None,
    ),
)

#: Column titles of the specification's Table 4.1, in its order.
RATING_COLUMNS = (
    "Visibility of surface",
    "Distinguishable items",
    "Showing bigger picture",
    "Responsiveness",
    "View control",
)


@dataclass(frozen=True)
class Timing:
    """Measured frame times of one technique, seconds."""

    full_s: tuple[float, ...]
    interactive_s: tuple[float, ...]
    interactive_factor: int

    @property
    def median_full_s(self) -> float:
        """Median full-resolution frame time."""
        return statistics.median(self.full_s)

    @property
    def median_interactive_s(self) -> float:
        """Median interactive (every k-th pixel) frame time."""
        return statistics.median(self.interactive_s)


@dataclass(frozen=True)
class Result:
    """One technique's image (a PNG carrying its scene) and its timing."""

    technique: Technique
    scene: Scene
    png: bytes
    timing: Timing


@dataclass(frozen=True)
class Exploration:
    """Everything the report shows."""

    facts: dict
    counts: np.ndarray
    edges: np.ndarray
    materials: tuple[Material, ...]
    joint: JointHistogram
    results: tuple[Result, ...]
    machine: dict[str, str] = field(default_factory=dict)
