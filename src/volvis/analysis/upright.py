"""Which way up a scanned object stands, for volumes that do not record the patient's axes.

About this technique: an object is scanned resting on its base (a bonsai on its pot, a piggy
bank on its plate, a teapot on its foot), and the base holds much of its mass. The default scan
view puts the volume's y = 0 at the top of the screen (``SCAN_VIEW``), which suits image slices
and the files that store their objects that way (pig8), but shows an object stored with its base
at y = 0 (the bonsai) upside down. So the object, the voxels outside the background (the material
that surrounds it, :func:`~volvis.analysis.materials.split_background`), has its
centre of mass along y compared with the middle of its extent along y: mass well towards
y = 0 means that the object stands on that end.
"""

from __future__ import annotations

import numpy as np

from volvis.analysis.histograms import JointHistogram, joint_histogram
from volvis.analysis.materials import (
    border_value,
    material_histogram,
    split_background,
    volume_materials,
)
from volvis.model import Volume

#: How far towards y = 0 (a fraction of half the object's extent along y) its centre of mass must
#: lie for the object to count as standing on that end.
BASE_SHIFT = 0.25


def mass_shift_y(volume: Volume, joint: JointHistogram | None = None) -> float | None:
    """Where the object's centre of mass lies along y: −1 at its y = 0 end, 0 in its middle, 1
    at its far end; None without a background to tell the object from (or one row of object)."""
    joint = joint if joint is not None else joint_histogram(volume)
    background, _ = split_background(
        volume_materials(volume, joint), material_histogram(joint), border_value(volume)
    )
    if background is None:
        return None
    data = volume.data
    rows = ((data < background.low) | (data >= background.high)).sum(axis=(0, 2), dtype=np.int64)
    occupied = np.flatnonzero(rows)
    if occupied.size < 2:
        return None
    first, last = int(occupied[0]), int(occupied[-1])
    centre = float(rows @ np.arange(rows.size)) / float(rows.sum())
    return (centre - 0.5 * (first + last)) / (0.5 * (last - first))


def stands_on_first_row(volume: Volume, joint: JointHistogram | None = None) -> bool:
    """Whether the object rests on its y = 0 end (its mass lies well towards it)."""
    shift = mass_shift_y(volume, joint)
    return shift is not None and shift < -BASE_SHIFT
