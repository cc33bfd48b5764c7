"""volvis: interactive, reproducible volume visualization by ray casting."""

from volvis.model import RenderMode, RenderSettings, Volume

__version__ = "0.1.0"


def read_volume(path, **options):
    """Read a volume file or DICOM folder; see :func:`volvis.io.read_volume`."""
    from volvis.io import read_volume as _read_volume

    return _read_volume(path, **options)


def render(volume, settings, **kwargs):
    """Render ``volume`` with ``settings``; see :func:`volvis.render.render`."""
    from volvis.render import render as _render

    return _render(volume, settings, **kwargs)


__all__ = ["RenderMode", "RenderSettings", "Volume", "__version__", "read_volume", "render"]
