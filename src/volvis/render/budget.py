"""A frame-time budget: the pixel factor k and sampling step that keep frames within a target time.

The same policy serves the app, a notebook and scripts. A frame is modelled as costing
``overhead + seconds_per_unit × units`` with ``units = rays × (RAY_COST_SAMPLES + sampled_depth
/ step)``: ``rays`` is the number of pixels cast (one per k×k block), ``sampled_depth`` the mean
length of ray that was sampled, in voxels of the smallest spacing (``samples × step / rays`` of
the last frame). Both are fitted to the last :data:`HISTORY_FRAMES` frames of the same
technique with medians (the overhead by Theil–Sen over frames of clearly different size, such as
the refinement passes, once :data:`FIT_FRAMES` are known; it is kept while the recent frames are
all alike), so one slow frame (a compile, a pause of the machine) does not throw the estimate
off.

:meth:`FrameBudget.plan` picks the finest frame predicted to fit the target from the ladder
k = 1 … :data:`MAX_FACTOR` at the user's step, then k = :data:`MAX_FACTOR` at the steps of
:data:`STEP_FACTORS` (the baked tables correct opacity for the step, so the look stays the
same). Where even the coarsest frame misses the target (the overhead alone nearly fills it),
a frame may miss the target by :data:`MISS_FACTOR` times as much: a much coarser picture that
is hardly faster is no better. It moves to a finer frame only when that is predicted to take at
most :data:`FINER_MARGIN` of the limit, so frames do not flicker between two plans.
:meth:`FrameBudget.refinement` is the sequence shown once the user pauses: the smallest k
that fits the target at the user's step (else :data:`MAX_FACTOR`), then k halved until the full
frame, leaving out the passes no finer than the frame on screen and those predicted to cost
more than :data:`REFINE_SHARE` of the full frame.
:func:`render_progressive` renders that sequence.
"""

from __future__ import annotations

import itertools
import math
import statistics
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

from volvis.model.settings import MAX_STEP_VOXELS, RenderSettings
from volvis.model.volume import Volume
from volvis.render.cut import frame_parts
from volvis.render.engine import RenderResult, render
from volvis.render.registry import MODES

#: Default target time of a frame while the user edits, milliseconds (30 frames a second).
TARGET_FRAME_MS = 33
#: Largest pixel factor k the budget chooses.
MAX_FACTOR = 8
#: Multiples of the user's step tried once k is at :data:`MAX_FACTOR`, finest first.
STEP_FACTORS = (1.0, 1.5, 2.0, 3.0, 4.0)
#: Frames the cost estimate is fitted to.
HISTORY_FRAMES = 9
#: Two frames tell the overhead apart from the cost per unit when one has this many times the
#: other's units; the overhead is fitted once this many frames are known.
SPREAD = 1.5
FIT_FRAMES = 3
#: A coarse pass is shown before the full frame only when predicted to take at most this share
#: of the full frame's time (a dearer one delays the full frame more than it shows).
REFINE_SHARE = 0.15
#: A finer frame than the current one is chosen when predicted to take at most this fraction of
#: the limit.
FINER_MARGIN = 0.8
#: Where even the coarsest frame misses the target, a frame may miss it by this many times as
#: much.
MISS_FACTOR = 1.25
#: The cost of starting a ray (box intersection, set-up), in samples.
RAY_COST_SAMPLES = 4.0


@dataclass(frozen=True)
class FramePass:
    """One frame to render and what it shows.

    Attributes
    ----------
    settings
        The settings to render with (the pixel factor k in ``sampling.interactive_factor``).
    interactive
        Pass ``interactive=True`` to :func:`volvis.render.render` (cast every k-th pixel).
    label
        What the frame shows, for a status line: ``"1/3 res, step 2"``, ``"refining 2/3"``,
        ``"full"``.
    """

    settings: RenderSettings
    interactive: bool
    label: str


def cast_rays(width_px: int, height_px: int, factor: int) -> int:
    """Rays cast for a ``width_px × height_px`` frame at pixel factor ``factor``."""
    return -(-width_px // factor) * -(-height_px // factor)


def level_label(factor: int, step_voxels: float | None) -> str:
    """What a frame at pixel factor ``factor`` shows, with its step when raised (else None)."""
    parts = [f"1/{factor} res"] if factor > 1 else []
    if step_voxels is not None:
        parts.append(f"step {step_voxels:.3g}")
    return ", ".join(parts) or "full"


def frame_settings(settings: RenderSettings, factor: int, step_factor: float) -> RenderSettings:
    """``settings`` at pixel factor ``factor`` and ``step_factor`` times the step."""
    sampling = settings.sampling
    step = min(sampling.step_voxels * step_factor, MAX_STEP_VOXELS)
    return settings.model_copy(
        update={
            "sampling": sampling.model_copy(
                update={"interactive_factor": factor, "step_voxels": step}
            )
        }
    )


def _shown_factor(settings: RenderSettings, on_screen: RenderSettings | None) -> float:
    """The k of ``on_screen`` where it is a frame of ``settings`` at their step (else infinity)."""
    if on_screen is None:
        return math.inf
    factor = on_screen.sampling.interactive_factor
    return factor if frame_settings(settings, factor, 1.0) == on_screen else math.inf


def _cost_key(settings: RenderSettings) -> tuple[object, ...]:
    """Frames with the same key share a cost estimate: the techniques of the frame's parts (both
    halves of a cut) and whether they shade."""
    return *(part.mode for part in frame_parts(settings)), settings.shading.enabled


@dataclass
class _Estimate:
    """The measured cost of one technique's frames: ``(units, seconds)`` of the last frames."""

    frames: deque[tuple[float, float]] = field(default_factory=lambda: deque(maxlen=HISTORY_FRAMES))
    overhead_s: float = 0.0
    sampled_depth_voxels: float = 0.0
    level: int = 0

    def add(self, units: float, seconds: float) -> None:
        """Record a frame and refit the overhead where frames of different size allow it."""
        self.frames.append((units, seconds))
        slopes = [
            (t2 - t1) / (u2 - u1)
            for (u1, t1), (u2, t2) in itertools.combinations(self.frames, 2)
            if max(u1, u2) > SPREAD * min(u1, u2)
        ]
        if slopes and len(self.frames) >= FIT_FRAMES:
            slope = max(statistics.median(slopes), 0.0)
            overhead = statistics.median(t - slope * u for u, t in self.frames)
            self.overhead_s = max(overhead, 0.0)

    def seconds(self, units: float) -> float:
        """Predicted seconds of a frame of ``units``."""
        per_unit = statistics.median(max(t - self.overhead_s, 0.0) / u for u, t in self.frames)
        return self.overhead_s + per_unit * units


class FrameBudget:
    """Chooses k and the step from the measured cost of the last frames.

    Parameters
    ----------
    target_ms
        Target time of a frame while the user edits, milliseconds; 0 turns the budget off:
        frames use the settings' own k and step, and the pause shows the full frame at once.
    """

    def __init__(self, target_ms: float = TARGET_FRAME_MS) -> None:
        self.target_ms = target_ms
        self._estimates: dict[tuple[object, bool], _Estimate] = {}

    @property
    def target_ms(self) -> float:
        """Target time of a frame, milliseconds (0: off)."""
        return self._target_ms

    @target_ms.setter
    def target_ms(self, value: float) -> None:
        self._target_ms = max(0.0, float(value))

    @property
    def enabled(self) -> bool:
        """Whether frames adapt to the target."""
        return self._target_ms > 0.0

    def reset(self) -> None:
        """Forget every measurement (another volume was opened)."""
        self._estimates.clear()

    def observe(self, result: RenderResult) -> None:
        """Learn from a rendered frame (its ``elapsed_s``, ``samples``, k and step)."""
        settings = result.settings
        image = settings.image
        rays = cast_rays(image.width, image.height, result.interactive_factor)
        per_ray = result.samples / rays
        estimate = self._estimates.setdefault(_cost_key(settings), _Estimate())
        estimate.add(rays * (RAY_COST_SAMPLES + per_ray), result.elapsed_s)
        estimate.sampled_depth_voxels = per_ray * settings.sampling.step_voxels

    def predict_ms(self, settings: RenderSettings, factor: int, step_factor: float = 1.0) -> float:
        """Predicted time of a frame of ``settings`` at ``factor`` and ``step_factor``, ms
        (NaN before a frame of its technique was observed)."""
        estimate = self._estimates.get(_cost_key(settings))
        if estimate is None:
            return math.nan
        image, step = settings.image, settings.sampling.step_voxels * step_factor
        rays = cast_rays(image.width, image.height, factor)
        return 1000.0 * estimate.seconds(
            rays * (RAY_COST_SAMPLES + estimate.sampled_depth_voxels / step)
        )

    def plan(self, settings: RenderSettings) -> FramePass:
        """The frame to render while the user edits ``settings``."""
        estimate = self._estimates.get(_cost_key(settings))
        if not self.enabled or estimate is None:
            factor = settings.sampling.interactive_factor
            return FramePass(settings, factor > 1, level_label(factor, None))
        levels = self._levels(settings)
        times_ms = [self.predict_ms(settings, *level) for level in levels]
        limit_ms = self._target_ms + MISS_FACTOR * max(times_ms[-1] - self._target_ms, 0.0)
        chosen = next(
            index
            for index, time_ms in enumerate(times_ms)
            if time_ms <= limit_ms * (1.0 if index >= estimate.level else FINER_MARGIN)
            or index == len(levels) - 1
        )
        estimate.level = chosen
        factor, step_factor = levels[chosen]
        framed = frame_settings(settings, factor, step_factor)
        raised = framed.sampling.step_voxels if step_factor > 1.0 else None
        return FramePass(framed, True, level_label(factor, raised))

    def refinement(
        self, settings: RenderSettings, on_screen: RenderSettings | None = None
    ) -> tuple[FramePass, ...]:
        """The frames shown, coarse to full, once the user pauses on ``settings``.

        ``on_screen`` is the interactive frame shown last (its settings); where it is a frame
        of ``settings`` at their step, the coarse passes no finer than it are left out.
        """
        if not self.enabled:
            return (FramePass(settings, False, "full"),)
        full_ms = self.predict_ms(settings, 1)
        if math.isnan(full_ms):
            factors = [settings.sampling.interactive_factor]
        else:
            target = self._target_ms
            fits = (k for k in range(1, MAX_FACTOR) if self.predict_ms(settings, k) <= target)
            factors = [next(fits, MAX_FACTOR)]
        while factors[-1] > 1:
            factors.append(factors[-1] // 2)
        shown = _shown_factor(settings, on_screen)
        factors = [
            k
            for k in factors[:-1]
            if k < shown and not self.predict_ms(settings, k) > REFINE_SHARE * full_ms  # or NaN
        ] + [1]
        count = len(factors)
        coarse = tuple(
            FramePass(frame_settings(settings, k, 1.0), True, f"refining {index}/{count}")
            for index, k in enumerate(factors[:-1], start=1)
        )
        return (*coarse, FramePass(settings, False, "full"))

    def _levels(self, settings: RenderSettings) -> list[tuple[int, float]]:
        """The ladder of ``(k, step factor)``, finest first (no step change where the technique
        does not sample along rays)."""
        levels = [(k, 1.0) for k in range(1, MAX_FACTOR + 1)]
        if "sampling" in MODES[settings.mode].sections:
            levels += [(MAX_FACTOR, factor) for factor in STEP_FACTORS[1:]]
        return levels


def render_progressive(
    volume: Volume,
    settings: RenderSettings,
    budget: FrameBudget | None = None,
    *,
    cancel: Callable[[], bool] | None = None,
) -> Iterator[RenderResult]:
    """Render ``settings`` coarse to full (:meth:`FrameBudget.refinement`), yielding each frame.

    ``budget`` (a new :class:`FrameBudget` unless given) learns from every frame; pass the same
    one again to keep its estimates. ``cancel`` is polled as by :func:`volvis.render.render`.
    """
    budget = budget if budget is not None else FrameBudget()
    for frame in budget.refinement(settings):
        result = render(volume, frame.settings, cancel=cancel, interactive=frame.interactive)
        budget.observe(result)
        yield result
