"""The frame-time budget: k, then the step, follow the measured cost; refinement coarse to full."""

from __future__ import annotations

import numpy as np
import pytest

from volvis.data import make_phantom
from volvis.model import RenderMode, RenderSettings
from volvis.model.settings import ImageSettings, Sampling
from volvis.model.transfer import ControlPoint, TransferFunction1D
from volvis.render import RenderResult, render
from volvis.render.budget import (
    MAX_FACTOR,
    REFINE_SHARE,
    STEP_FACTORS,
    FrameBudget,
    cast_rays,
    frame_settings,
    level_label,
    render_progressive,
)

SETTINGS = RenderSettings(image=ImageSettings(width=851, height=774))


class Machine:
    """Fake timings: a fixed cost per frame plus costs per ray and per sample, unlike the
    budget's own model, and the samples a ray takes through ``depth_voxels`` of volume."""

    def __init__(
        self, per_sample_ns: float, depth_voxels: float = 200.0, overhead_s: float = 0.002
    ) -> None:
        self.per_sample_ns = per_sample_ns
        self.depth_voxels = depth_voxels
        self.overhead_s = overhead_s
        self.outlier_s = 0.0

    def run(self, settings: RenderSettings, factor: int) -> RenderResult:
        rays = cast_rays(settings.image.width, settings.image.height, factor)
        samples = int(rays * self.depth_voxels / settings.sampling.step_voxels)
        elapsed_s = self.overhead_s + rays * 10e-9 + samples * self.per_sample_ns * 1e-9
        elapsed_s += self.outlier_s
        return RenderResult(np.zeros((1, 1, 3), np.float32), settings, elapsed_s, samples, factor)

    def frame(self, budget: FrameBudget, settings: RenderSettings = SETTINGS) -> RenderResult:
        """One frame of a drag: planned, rendered, observed."""
        planned = budget.plan(settings)
        result = self.run(planned.settings, planned.settings.sampling.interactive_factor)
        budget.observe(result)
        return result


def drag(machine: Machine, budget: FrameBudget, frames: int = 12) -> list[RenderResult]:
    return [machine.frame(budget) for _ in range(frames)]


def coarse_factors(passes) -> list[int]:
    """The k of each pass before the full frame."""
    return [p.settings.sampling.interactive_factor for p in passes[:-1]]


def plan_of(result: RenderResult) -> tuple[int, float]:
    return result.interactive_factor, result.settings.sampling.step_voxels


def test_frames_converge_to_the_finest_plan_within_the_target():
    machine, budget = Machine(per_sample_ns=2.0), FrameBudget(33)
    results = drag(machine, budget)
    last = results[-4:]
    assert len({plan_of(r) for r in last}) == 1, "the plan settles"
    factor, step = plan_of(last[-1])
    assert last[-1].elapsed_s * 1000 <= 33
    assert machine.run(SETTINGS, factor - 1).elapsed_s * 1000 > 33 * 0.8, "no finer plan fits"
    assert step == SETTINGS.sampling.step_voxels


def test_a_costlier_scene_raises_k_first_then_the_step():
    plans = []
    for per_sample_ns in (0.005, 0.5, 2.0, 8.0, 30.0, 80.0):
        budget = FrameBudget(33)
        plans.append(plan_of(drag(Machine(per_sample_ns), budget)[-1]))
    assert plans == sorted(plans), "each costlier scene gets a coarser plan"
    assert plans[0] == (1, 1.0) and plans[-1][0] == MAX_FACTOR and plans[-1][1] > 1.0
    assert all(step == 1.0 for factor, step in plans if factor < MAX_FACTOR)


def test_the_plan_drops_back_when_frames_get_cheaper():
    machine, budget = Machine(per_sample_ns=30.0), FrameBudget(33)
    heavy = plan_of(drag(machine, budget)[-1])
    machine.depth_voxels = 20.0  # e.g. an opaque transfer function: rays stop early
    light = plan_of(drag(machine, budget)[-1])
    assert light < heavy and light[1] == 1.0


def test_the_plan_is_clamped_at_both_ends():
    slow = [plan_of(r) for r in drag(Machine(per_sample_ns=1e5), FrameBudget(1))]
    assert slow[-1][0] == MAX_FACTOR and slow[-1][1] > 1.0
    assert max(slow) <= (MAX_FACTOR, STEP_FACTORS[-1])
    fast = drag(Machine(per_sample_ns=1e-4), FrameBudget(33))[-1]
    assert plan_of(fast) == (1, 1.0)


def test_a_fixed_cost_over_the_target_keeps_the_picture_rather_than_gain_little():
    machine = Machine(per_sample_ns=1.0, overhead_s=0.05)
    factor, step = plan_of(drag(machine, FrameBudget(33))[-1])
    coarsest_ms = (
        1000 * machine.run(frame_settings(SETTINGS, MAX_FACTOR, 4.0), MAX_FACTOR).elapsed_s
    )
    assert coarsest_ms > 33
    assert factor < MAX_FACTOR and step == 1.0
    assert 1000 * machine.run(SETTINGS, factor).elapsed_s <= 33 + 1.5 * (coarsest_ms - 33)


def test_one_slow_frame_does_not_change_the_plan():
    machine, budget = Machine(per_sample_ns=2.0), FrameBudget(33)
    settled = plan_of(drag(machine, budget)[-1])
    machine.outlier_s = 5.0
    machine.frame(budget)
    machine.outlier_s = 0.0
    assert plan_of(machine.frame(budget)) == settled


def test_a_technique_without_a_step_only_changes_k():
    budget = FrameBudget(33)
    slicer = SETTINGS.model_copy(update={"mode": RenderMode.SLICER})
    machine = Machine(per_sample_ns=1e5)
    plans = [plan_of(machine.frame(budget, slicer)) for _ in range(12)]
    assert plans[-1][0] > 3 and {step for _, step in plans} == {1.0}


def test_before_any_frame_the_settings_factor_is_used():
    budget = FrameBudget(33)
    planned = budget.plan(SETTINGS)
    assert planned.settings == SETTINGS and planned.interactive and planned.label == "1/3 res"
    coarse, full = budget.refinement(SETTINGS)
    assert coarse.settings == SETTINGS and coarse.interactive and coarse.label == "refining 1/2"
    assert full.settings == SETTINGS and not full.interactive and full.label == "full"


def test_refinement_halves_k_from_the_coarsest_fitting_frame_while_a_pass_is_cheap():
    machine, budget = Machine(per_sample_ns=30.0), FrameBudget(33)
    drag(machine, budget)
    passes = budget.refinement(SETTINGS)
    factors = coarse_factors(passes)
    assert factors == [MAX_FACTOR, MAX_FACTOR // 2], "k = 2 would cost a quarter of the full frame"
    assert all(p.settings.sampling.step_voxels == 1.0 and p.interactive for p in passes[:-1])
    full_s = machine.run(SETTINGS, 1).elapsed_s
    assert all(machine.run(SETTINGS, k).elapsed_s <= REFINE_SHARE * full_s for k in factors)
    count = len(passes)
    assert [p.label for p in passes] == [f"refining {i}/{count}" for i in range(1, count)] + [
        "full"
    ]
    assert passes[-1].settings == SETTINGS and not passes[-1].interactive


def test_refinement_leaves_out_passes_no_finer_than_the_drag_frame_on_screen():
    machine, budget = Machine(per_sample_ns=8.0), FrameBudget(33)
    on_screen = drag(machine, budget)[-1].settings
    shown_k = on_screen.sampling.interactive_factor
    every = budget.refinement(SETTINGS)
    assert coarse_factors(every)[0] >= shown_k
    passes = budget.refinement(SETTINGS, on_screen)
    assert coarse_factors(passes) == [k for k in coarse_factors(every) if k < shown_k]
    assert passes[-1].label == "full"
    elsewhere = on_screen.model_copy(update={"mode": RenderMode.MIP})
    assert budget.refinement(SETTINGS, elsewhere) == every


def test_a_budget_that_is_off_keeps_the_settings():
    machine, budget = Machine(per_sample_ns=30.0), FrameBudget(0)
    assert not budget.enabled
    assert {plan_of(r) for r in drag(machine, budget)} == {(3, 1.0)}
    (full,) = budget.refinement(SETTINGS)
    assert full.settings == SETTINGS and not full.interactive


def test_labels_say_what_a_frame_shows():
    assert level_label(3, None) == "1/3 res"
    assert level_label(8, 2.0) == "1/8 res, step 2"
    assert level_label(1, None) == "full"


@pytest.fixture(scope="module")
def sphere():
    return make_phantom("sphere", n=48)


def small(volume, **fields) -> RenderSettings:
    tf = TransferFunction1D(
        points=(ControlPoint(value=0, a=0), ControlPoint(value=200, r=0.9, g=0.8, b=0.6, a=0.08))
    )
    return RenderSettings.for_volume(volume, image=ImageSettings(width=64, height=64), tf1d=tf)


@pytest.mark.parametrize("step_factor", [2.0, STEP_FACTORS[-1]])
def test_a_larger_step_keeps_the_look(sphere, step_factor):
    """The baked table corrects opacity for the step: a semi-transparent ball keeps its mean
    brightness (without the correction it would drop by about half per doubling)."""
    settings = small(sphere)
    coarse = settings.model_copy(update={"sampling": Sampling(step_voxels=step_factor)})
    base_mean = render(sphere, settings).image.mean()
    assert base_mean > 0.05
    assert render(sphere, coarse).image.mean() == pytest.approx(base_mean, rel=0.01)


def test_render_progressive_yields_coarse_to_full_frames(sphere):
    settings = small(sphere)
    results = list(render_progressive(sphere, settings))
    assert [r.interactive_factor for r in results] == [3, 1]
    assert results[-1].settings == settings
    np.testing.assert_array_equal(results[-1].image, render(sphere, settings).image)
