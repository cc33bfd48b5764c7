"""The docked panels: volume information and renderer settings."""

from volvis.gui.panels.renderer import RendererPanel
from volvis.gui.panels.volume_info import VolumeInfoPanel

__all__ = ["RendererPanel", "VolumeInfoPanel"]
