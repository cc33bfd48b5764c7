"""Fixtures of the render tests: each renderer in turn, and the engine module."""

from __future__ import annotations

import pytest
from tests.render.helpers import ENGINE, REFERENCE, Renderer


@pytest.fixture(params=[REFERENCE, ENGINE], ids=lambda r: r.name)
def renderer(request) -> Renderer:
    """Each implementation in turn: the oracles must hold for the reference and the engine."""
    return request.param


@pytest.fixture(scope="session")
def engine():
    """The ``volvis.render`` module."""
    import volvis.render

    return volvis.render
