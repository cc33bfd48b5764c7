"""Fixtures of the command-line tests: run ``main(argv)`` and capture what it prints."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from volvis.cli.main import main

#: Small image size of the render tests (fast, still more than one row band).
SIZE = "48x40"
#: A small analytic phantom as command-line arguments.
PHANTOM = [
    "--phantom",
    "nested_shells",
    "--phantom-param",
    "n=24",
    "--phantom-param",
    "radius_fractions=[0.2,0.45]",
    "--phantom-param",
    "values=[250,120]",
]


@dataclass(frozen=True)
class Outcome:
    """Exit status and captured output of one ``volvis`` run."""

    code: int
    out: str
    err: str


@pytest.fixture
def volvis(capsys: pytest.CaptureFixture[str]) -> Callable[..., Outcome]:
    """Run ``volvis ARGS...`` in-process; returns its exit status and output."""

    def run(*argv: str | Path) -> Outcome:
        capsys.readouterr()
        code = main([str(a) for a in argv])
        captured = capsys.readouterr()
        return Outcome(code, captured.out, captured.err)

    return run


def blob(shape_zyx: tuple[int, int, int] = (14, 18, 22)) -> np.ndarray:
    """An asymmetric uint8 blob: an off-centre ellipsoid of 200 with a denser core of 250."""
    z, y, x = np.indices(shape_zyx, dtype=np.float64)
    nz, ny, nx = shape_zyx
    r = np.sqrt(
        ((x - 0.45 * nx) / (0.35 * nx)) ** 2
        + ((y - 0.5 * ny) / (0.3 * ny)) ** 2
        + ((z - 0.55 * nz) / (0.3 * nz)) ** 2
    )
    data = np.where(r < 1.0, 200.0, 0.0) + np.where(r < 0.4, 50.0, 0.0)
    return data.astype(np.uint8)


@pytest.fixture
def npy_volume(tmp_path: Path) -> Path:
    """A small ``.npy`` volume in ``tmp_path``."""
    path = tmp_path / "blob.npy"
    np.save(path, blob())
    return path
