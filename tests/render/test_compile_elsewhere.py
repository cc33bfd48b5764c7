"""A front end's compile runs in another process: at once when the kernel is cached, a process
per missing kernel (shared by the frames that wait for it), and a wait that can be cancelled."""

from __future__ import annotations

import numpy as np

from volvis.model import RenderMode, RenderSettings, Volume
from volvis.render import warmup


class _Running:
    """A stand-in for a compile process that never ends."""

    exitcode = None

    def __init__(self) -> None:
        self.joins = 0

    def is_alive(self) -> bool:
        return True

    def join(self, _timeout: float) -> None:
        self.joins += 1


def _volume(dtype: str = "int8") -> Volume:
    return Volume(np.zeros((2, 2, 2), dtype=dtype))


def test_a_cached_kernel_needs_no_process(monkeypatch):
    monkeypatch.setattr(warmup, "kernel_cached", lambda _volume, _settings: True)
    monkeypatch.setattr(warmup, "_compile_process", lambda *_args: (_ for _ in ()).throw(OSError))
    asked = []
    ready = warmup.compile_elsewhere(
        _volume(), RenderSettings(mode=RenderMode.MIP), on_compile=lambda: asked.append(1)
    )
    assert ready and not asked, "no compile, no preview"


def test_a_missing_kernel_is_compiled_by_one_process_for_its_kernel_and_kernel_type(monkeypatch):
    started = []
    monkeypatch.setattr(warmup, "kernel_cached", lambda _volume, _settings: False)
    monkeypatch.setattr(
        warmup, "_compile_process", lambda *args: started.append(args) or _Running()
    )
    polls = iter([False, False, True])
    asked = []
    done = warmup.compile_elsewhere(
        _volume("int8"),
        RenderSettings(mode=RenderMode.TF2D),
        cancel=lambda: next(polls),
        on_compile=lambda: asked.append(1),
    )
    assert done is False, "a cancelled wait says the kernel is not ready"
    assert asked == [1], "the front end hears of the compile before it starts"
    ((modes, dtype),) = started
    assert RenderMode.COMPOSITE in modes and RenderMode.TF2D in modes  # one kernel, both modes
    assert dtype == "int16"  # the kernel type that reads int8 volumes


def test_frames_waiting_for_the_same_kernel_share_its_process(monkeypatch):
    created = []

    class _Context:
        def Process(self, **_kwargs):
            process = _Running()
            process.start = lambda: None
            created.append(process)
            return process

    monkeypatch.setattr(warmup.multiprocessing, "get_context", lambda _method: _Context())
    monkeypatch.setattr(warmup, "_compiling", {})
    modes = (RenderMode.MIP,)
    first = warmup._compile_process(modes, "float64")
    assert warmup._compile_process(modes, "float64") is first
    assert warmup._compile_process(modes, "uint16") is not first
    assert len(created) == 2


def test_a_running_warm_up_is_waited_for_instead_of_compiling_twice(monkeypatch):
    cached = iter([False, False, True])
    monkeypatch.setattr(warmup, "kernel_cached", lambda _volume, _settings: next(cached))
    monkeypatch.setattr(warmup, "warming_up", lambda: True)
    monkeypatch.setattr(warmup, "_compile_process", lambda *_args: (_ for _ in ()).throw(OSError))
    monkeypatch.setattr(warmup.time, "sleep", lambda _s: None)
    assert warmup.compile_elsewhere(_volume(), RenderSettings(mode=RenderMode.MIP))


def test_the_warm_up_lock_tells_whether_a_warm_up_runs(monkeypatch, tmp_path):
    monkeypatch.setattr(warmup, "cache_folder", lambda: tmp_path)
    assert not warmup.warming_up()
    with warmup._one_at_a_time():
        assert warmup.warming_up()
    assert not warmup.warming_up()


def test_the_apps_first_technique_compiles_first():
    assert RenderSettings().mode in warmup._kernel_modes()[0]


def test_a_cut_with_caps_compiles_each_of_its_kernels_in_a_process_of_its_own(monkeypatch):
    from volvis.model.settings import CapStyle, Clip, ClipPlane, CutPlane, FrontHalf

    started = []
    monkeypatch.setattr(warmup, "kernel_cached", lambda _volume, _settings: False)
    monkeypatch.setattr(warmup, "_compile_process", lambda *args: started.append(args) or _Exited())
    volume = Volume(np.zeros((4, 4, 4), dtype="uint8"))
    cut = CutPlane(
        point_xyz=(1.5, 1.5, 1.5), normal_xyz=(0.0, 0.0, 1.0), front=FrontHalf(mode="mip")
    )
    facing = ClipPlane(point_xyz=(1.5, 1.5, 1.5), normal_xyz=(0.0, 0.0, -1.0))
    clip = Clip(planes=(facing,), cut=cut, cap=CapStyle.GREY)
    settings = RenderSettings(mode=RenderMode.ISOSURFACE, clip=clip)
    assert warmup.compile_elsewhere(volume, settings)
    groups = {modes for modes, _dtype in started}
    assert {(RenderMode.MIP,), (RenderMode.ISOSURFACE,), (RenderMode.SLICER,)} <= groups
    assert len(groups) == 3 and warmup.LAYERING_MODE is RenderMode.SLICER


class _Exited:
    """A stand-in for a compile process that has ended well."""

    exitcode = 0

    def is_alive(self) -> bool:
        return False
