"""volvis in Jupyter: the interactive explorer and pictures that carry their scene.

``volvis.show(volume_or_path, **settings)`` returns a :class:`VolumeExplorer`: the view rendered
in the kernel (trackball drag, wheel zoom, pan, double-click reset; k×k frames while dragging and
the full frame after the idle pause, as in the desktop app) with its controls beside it.
:func:`render` renders one frame that a notebook displays as a PNG carrying its scene.
Needs the ``notebook`` extra (jupyter_rfb, ipywidgets); see docs/notebook.md.
"""

from volvis.notebook.pictures import (
    MissingReference,
    SideBySide,
    open_volume,
    render,
    side_by_side,
    with_scene,
)
from volvis.notebook.widget import VolumeExplorer, show

__all__ = [
    "MissingReference",
    "SideBySide",
    "VolumeExplorer",
    "open_volume",
    "render",
    "show",
    "side_by_side",
    "with_scene",
]
