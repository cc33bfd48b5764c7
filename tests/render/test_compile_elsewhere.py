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
    assert warmup.compile_elsewhere(_volume(), RenderSettings(mode=RenderMode.MIP))


def test_a_missing_kernel_is_compiled_by_one_process_for_its_kernel_and_kernel_type(monkeypatch):
    started = []
    monkeypatch.setattr(warmup, "kernel_cached", lambda _volume, _settings: False)
    monkeypatch.setattr(
        warmup, "_compile_process", lambda *args: started.append(args) or _Running()
    )
    polls = iter([False, False, True])
    done = warmup.compile_elsewhere(
        _volume("int8"), RenderSettings(mode=RenderMode.TF2D), cancel=lambda: next(polls)
    )
    assert done is False, "a cancelled wait says the kernel is not ready"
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
