"""``--workers N`` and ``--scheduler ADDRESS`` on render, animate and explore: the frames come
from a Dask cluster and match this process's; an unreachable scheduler is one clear error."""

from __future__ import annotations

import time

import numpy as np
import pytest
from tests.cli.conftest import PHANTOM, SIZE

from volvis.io.png import read_png

pytest.importorskip("distributed")


def test_render_on_local_workers_matches_this_process(volvis, tmp_path):
    here, there = tmp_path / "here.png", tmp_path / "there.png"
    assert volvis("render", *PHANTOM, "--size", SIZE, "-o", here).code == 0
    result = volvis("render", *PHANTOM, "--size", SIZE, "--workers", "2", "-o", there)
    assert result.code == 0, result.err
    assert "on 2 Dask workers at tcp://" in result.out
    difference = read_png(there)[0].astype(int) - read_png(here)[0].astype(int)
    assert np.abs(difference).max() <= 1


def test_animate_and_explore_take_workers(volvis, tmp_path):
    movie = tmp_path / "spin.gif"
    result = volvis("animate", *PHANTOM, "--size", "24x24", "--frames", "2", "--workers", "2",
                    "-o", movie)  # fmt: skip
    assert result.code == 0, result.err
    assert movie.stat().st_size > 0 and "Dask workers" in result.out
    report = tmp_path / "report"
    result = volvis("explore", *PHANTOM, "--size", "24x24", "--repeats", "1", "--workers", "1",
                    "-o", report)  # fmt: skip
    assert result.code == 0, result.err
    assert "Dask cluster at tcp://" in (report / "index.html").read_text(encoding="utf-8")


def test_an_unreachable_scheduler_is_one_error_within_15_s(volvis, tmp_path):
    start = time.perf_counter()
    result = volvis("render", *PHANTOM, "--scheduler", "tcp://127.0.0.1:9", "-o",
                    tmp_path / "x.png")  # fmt: skip
    assert time.perf_counter() - start < 15.0
    assert result.code == 2
    lines = result.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("volvis: error: cannot reach the Dask scheduler")
    assert not (tmp_path / "x.png").exists()


def test_workers_and_scheduler_exclude_each_other(volvis, tmp_path):
    result = volvis("render", *PHANTOM, "--workers", "2", "--scheduler", "tcp://127.0.0.1:9",
                    "-o", tmp_path / "x.png")  # fmt: skip
    assert result.code == 2 and "not allowed with" in result.err
