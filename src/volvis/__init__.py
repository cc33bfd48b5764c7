"""volvis: interactive, reproducible volume visualization by ray casting.

``volvis.read_volume(path)`` reads any supported file or DICOM folder; the renderer is
``volvis.render.render(volume, settings)`` (imported on demand, it loads Numba).
"""

from volvis.model import RenderMode, RenderSettings, Volume

__version__ = "0.1.0"


def read_volume(path, **options):
    """Read a volume file or DICOM folder; see :func:`volvis.io.read_volume`."""
    from volvis.io import read_volume as _read_volume

    return _read_volume(path, **options)


__all__ = ["RenderMode", "RenderSettings", "Volume", "__version__", "read_volume"]
