"""volvis: interactive, reproducible volume visualization by ray casting.

``volvis.read_volume(path)`` reads any supported file or DICOM folder; the renderer is
``volvis.render.render(volume, settings)`` (imported on demand, it loads Numba). In Jupyter,
``volvis.show(volume_or_path, **settings)`` explores a volume interactively (the ``notebook``
extra; see :mod:`volvis.notebook`).
"""

from volvis.model import RenderMode, RenderSettings, Volume

__version__ = "0.1.0"


def read_volume(path, **options):
    """Read a volume file or DICOM folder; see :func:`volvis.io.read_volume`."""
    from volvis.io import read_volume as _read_volume

    return _read_volume(path, **options)


def show(volume_or_path, **settings):
    """Explore a volume in a Jupyter notebook: an interactive view with its controls.

    Parameters
    ----------
    volume_or_path
        A :class:`Volume` (from :func:`read_volume`) or a path to read.
    **settings
        Settings sections to start from, validated: ``mode="mip"``,
        ``image={"width": 256, "height": 256}``, ``shading={"enabled": True}``; or
        ``settings=`` (a :class:`RenderSettings`), ``reference=`` (how scenes name a volume not
        read from a path alone), ``idle_delay_s=`` (the pause before the full frame, 1 s) and
        ``target_frame_ms=`` (the frame time aimed at while dragging, 33 ms).

    Returns
    -------
    volvis.notebook.VolumeExplorer
        The widget: ``.settings`` (the current :class:`RenderSettings`), ``.scene()``,
        ``.save_png(path)``, ``.update(**settings)``, ``.wait()``.

    Raises
    ------
    TypeError
        A keyword is not one of the above (the message names the valid ones).
    pydantic.ValidationError
        A value is not valid for its setting.
    """
    from volvis.notebook import show as _show

    return _show(volume_or_path, **settings)


__all__ = ["RenderMode", "RenderSettings", "Volume", "__version__", "read_volume", "show"]
