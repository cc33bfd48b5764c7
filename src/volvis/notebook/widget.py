"""The notebook explorer: the rendered view (a jupyter_rfb remote frame buffer) and its controls.

Rendering happens in the kernel, off its thread. Pointer events and controls edit one
:class:`~volvis.document.Document`, as in the desktop app; its ``settings_changed`` drives a
:class:`~volvis.notebook.frames.FrameScheduler` (the app's policy and
:class:`~volvis.render.budget.FrameBudget`: k×k frames while dragging, coarse to full frames after
the idle pause) that asks a :class:`~volvis.render.frame_queue.FrameWorker` (latest request wins)
for frames. A finished frame is converted to RGBA on the worker thread and handed to the kernel's
event loop (``call_soon_threadsafe``), where the view asks jupyter_rfb to draw it; jupyter_rfb
sends it to the page (JPEG while frames stream, a lossless PNG once they stop) and holds back
when the page has not confirmed the frames in flight, so a slow connection drops frames rather
than queueing them. The kernel itself only handles events: it stays responsive while frames
render.
"""

from __future__ import annotations

import asyncio
import os
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import ipywidgets as widgets
import numpy as np
from jupyter_rfb import RemoteFrameBuffer

from volvis.document import Document
from volvis.io.png import write_png
from volvis.model.scene import Scene
from volvis.model.settings import RenderSettings
from volvis.notebook.controls import Controls
from volvis.notebook.events import ViewGestures
from volvis.notebook.frames import FrameScheduler
from volvis.notebook.pictures import (
    Opened,
    check_keywords,
    open_volume,
    scene_of,
    settings_for,
    with_scene,
)
from volvis.render import RenderResult, render
from volvis.render.budget import TARGET_FRAME_MS, FrameBudget
from volvis.render.frame_queue import FrameRequest, FrameWorker
from volvis.render.levels import detail_label
from volvis.scheduler import IDLE_DELAY_S

#: Seconds :meth:`VolumeExplorer.wait` waits for the full frame unless told otherwise.
WAIT_TIMEOUT_S = 120.0
#: The keywords of :class:`VolumeExplorer` besides the settings sections.
EXPLORER_OPTIONS = ("settings", "reference", "idle_delay_s", "target_frame_ms")


class RenderView(RemoteFrameBuffer):
    """The rendered frame; its pointer events go to ``gestures``.

    Parameters
    ----------
    gestures
        What the view's pointer events do to the camera.
    size_px
        ``(width, height)`` of the view in CSS pixels (the frame is stretched to fill it).
    """

    def __init__(self, gestures: ViewGestures, size_px: tuple[int, int]) -> None:
        super().__init__(resizable=False, cursor="grab")
        self._gestures = gestures
        self._frame: np.ndarray | None = None
        self.set_size(*size_px)

    @property
    def frame(self) -> np.ndarray | None:
        """The frame shown, uint8 ``(H, W, 4)`` RGBA (None before the first)."""
        return self._frame

    def set_size(self, width_px: int, height_px: int) -> None:
        """Show the view at ``width_px × height_px`` CSS pixels."""
        self.css_width, self.css_height = f"{width_px}px", f"{height_px}px"
        self._gestures.resize(width_px, height_px)

    def show_frame(self, rgba: np.ndarray) -> None:
        """Show ``rgba`` next (call on the kernel's event loop)."""
        self._frame = rgba
        self.request_draw()

    def get_frame(self) -> np.ndarray | None:
        """The frame for jupyter_rfb's next draw."""
        return self._frame

    def handle_event(self, event: Mapping[str, Any]) -> None:
        """Apply one jupyter_rfb event: a resize tells the gestures the view's size, the rest
        are camera gestures."""
        if event.get("type", event.get("event_type")) == "resize":
            self._gestures.resize(float(event["width"]), float(event["height"]))
        elif self._gestures.handle(event):
            self.cursor = "grabbing" if self._gestures.dragging else "grab"


class VolumeExplorer(widgets.HBox):
    """A volume's interactive view with its controls, rendered in the kernel.

    Made by :func:`volvis.show`; see the module docstring for how frames are scheduled.

    Parameters
    ----------
    opened
        The volume and its reference.
    settings
        The first settings.
    idle_delay_s
        Seconds without an edit before the full frame.
    target_frame_ms
        Target time of a frame while dragging, milliseconds (0: the settings' own k).
    render_function
        The renderer (:func:`volvis.render.render` unless given; tests pass a slower one).
    """

    def __init__(
        self,
        opened: Opened,
        settings: RenderSettings,
        *,
        idle_delay_s: float = IDLE_DELAY_S,
        target_frame_ms: float = TARGET_FRAME_MS,
        render_function: Callable[..., RenderResult] = render,
    ) -> None:
        self.document = Document()
        """The document every control and gesture edits."""
        self.document.open(opened.volume, opened.reference, settings)
        self._reference = opened.reference
        self._loop = _running_loop()
        self._lock = threading.Lock()
        self._full: RenderResult | None = None
        self._failure: tuple[RenderSettings, str] | None = None
        image = settings.image
        self.gestures = ViewGestures(self.document, (image.width, image.height))
        self.view = RenderView(self.gestures, (image.width, image.height))
        self.controls = Controls(self.document)
        super().__init__(children=[self.view, self.controls])
        self.worker = FrameWorker(render_function)
        self.scheduler = FrameScheduler(
            self.document, self.worker, idle_delay_s, FrameBudget(target_frame_ms)
        )
        self.worker.frame_ready.connect(self._on_frame)
        self.worker.frame_failed.connect(self._on_failure)
        self.document.image_changed.connect(lambda im: self.view.set_size(im.width, im.height))
        self.scheduler.render_full()

    # -- the public face ---------------------------------------------------------------------

    @property
    def settings(self) -> RenderSettings:
        """The settings shown now (a frozen, validated snapshot)."""
        return self.document.settings

    @property
    def result(self) -> RenderResult | None:
        """The last full frame, which displays as a PNG carrying its scene (None before it)."""
        with self._lock:
            return self._full

    def scene(self) -> Scene:
        """The scene shown now: the volume's reference, the settings and this build.

        Raises
        ------
        volvis.notebook.pictures.MissingReference
            The volume was built in memory, so no scene can name it.
        """
        return scene_of(self._reference, self.settings)

    def update(self, settings: RenderSettings | None = None, **fields: Any) -> None:
        """Change the settings from code, as :func:`volvis.show`'s keywords do
        (``update(mode="mip")``, ``update(shading={"enabled": True})``); one undo step.

        Raises
        ------
        TypeError
            A keyword is not a settings section (the message names the valid ones).
        pydantic.ValidationError
            A value is not valid.
        """
        base = settings if settings is not None else self.settings
        chosen = settings_for(self.document.volume, base, fields, caller="update")
        self.document.replace_settings(chosen)

    def wait(self, timeout_s: float = WAIT_TIMEOUT_S) -> RenderResult:
        """Block until the full frame of the current settings is rendered, and return it.

        For scripts and notebooks run top to bottom; interactively the view fills in by itself.

        Raises
        ------
        RuntimeError
            The frame failed to render (the message says why).
        TimeoutError
            It did not arrive within ``timeout_s`` seconds.
        """
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            settings = self.settings
            with self._lock:
                full, failure = self._full, self._failure
            if full is not None and full.settings == settings:
                return full
            if failure is not None and failure[0] == settings:
                raise RuntimeError(f"the frame could not be rendered: {failure[1]}")
            self.worker.wait_idle(0.05)
            time.sleep(0.005)
        raise TimeoutError(f"the full frame did not arrive within {timeout_s:g} s")

    def save_png(self, path: str | os.PathLike[str]) -> Path:
        """Write the full frame of the current settings to ``path`` as a PNG carrying its scene
        (rendered now unless it is already on screen); returns the path.

        Raises
        ------
        volvis.notebook.pictures.MissingReference
            The volume was built in memory, so no scene can name it.
        """
        scene = self.scene()
        full = self.result
        if full is None or full.settings != scene.settings:
            full = render(self.document.volume, scene.settings)
        write_png(path, full.rgba8(), scene)
        return Path(path)

    def close(self) -> None:
        """Stop rendering and close the widgets."""
        self.scheduler.close()
        self.worker.shutdown()
        self.controls.tf1d.close()
        self.view.close()
        super().close()

    def _repr_mimebundle_(self, **kwargs: Any) -> Any:
        """The widget for live front ends, and the last full frame as a PNG carrying its scene
        for static ones (nbconvert, a notebook viewer)."""
        bundle = super()._repr_mimebundle_(**kwargs)
        full = self.result
        data = bundle[0] if isinstance(bundle, tuple) else bundle
        if isinstance(data, dict) and full is not None:
            png = full._repr_png_()
            if png is not None:
                data["image/png"] = png
        return bundle

    # -- frames arrive on the worker thread ---------------------------------------------------

    def _on_frame(self, result: RenderResult, request: FrameRequest) -> None:
        rgba = result.rgba8()
        if not request.interactive:
            with self._lock:
                self._full = with_scene(result, self._reference)
        detail = detail_label(result.level, request.volume.data.shape)
        label = " · ".join(
            part for part in (request.label, detail, f"{1000.0 * result.elapsed_s:.0f} ms") if part
        )
        self._on_loop(lambda: self._present(rgba, label))

    def _on_failure(self, request: FrameRequest, message: str) -> None:
        with self._lock:
            self._failure = (request.settings, message)
        self._on_loop(lambda: self.controls.say(message, error=True))

    def _present(self, rgba: np.ndarray, label: str) -> None:
        self.view.show_frame(rgba)
        self.controls.say(label)

    def _on_loop(self, callback: Callable[[], None]) -> None:
        """Run ``callback`` on the kernel's event loop (at once where there is none)."""
        if self._loop is None or self._loop.is_closed():
            callback()
        else:
            self._loop.call_soon_threadsafe(callback)


def _running_loop() -> asyncio.AbstractEventLoop | None:
    """The kernel's event loop (None outside one: a plain script or a test)."""
    try:
        return asyncio.get_running_loop()
    except RuntimeError:
        return None


def show(volume_or_path: Any, **keywords: Any) -> VolumeExplorer:
    """See :func:`volvis.show` (this is its implementation)."""
    check_keywords(keywords, caller="volvis.show", options=EXPLORER_OPTIONS)
    options = {key: keywords.pop(key) for key in EXPLORER_OPTIONS if key in keywords}
    opened = open_volume(volume_or_path, options.pop("reference", None))
    settings = settings_for(
        opened.volume,
        options.pop("settings", None),
        keywords,
        caller="volvis.show",
        options=EXPLORER_OPTIONS,
    )
    return VolumeExplorer(opened, settings, **options)
