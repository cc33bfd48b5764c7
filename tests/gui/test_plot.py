"""The editors' shared drawing: round axis ticks and labels kept apart."""

from __future__ import annotations

import pytest

pytest.importorskip("PySide6")

from volvis.gui.plot import nice_ticks, spread


@pytest.mark.parametrize(
    "low, high, min_step, ticks",
    [
        (0.0, 1.0, 0.4, [0.0, 0.5, 1.0]),
        (0.0, 255.0, 47.0, [0.0, 50.0, 100.0, 150.0, 200.0, 250.0]),
        (-1000.0, 1988.0, 700.0, [-1000.0, 0.0, 1000.0]),
        (3.0, 9.0, 1.5, [4.0, 6.0, 8.0]),
        (5.0, 5.0, 1.0, [5.0]),
    ],
)
def test_ticks_are_round_steps_at_least_as_far_apart_as_asked(low, high, min_step, ticks):
    assert nice_ticks(low, high, min_step) == pytest.approx(ticks)


def test_spread_keeps_labels_apart_and_inside():
    assert spread([10.0, 11.0, 50.0], 8.0, 0.0, 100.0) == [10.0, 18.0, 50.0]
    assert spread([1.0, 2.0], 8.0, 4.0, 100.0) == [4.0, 12.0]
    assert spread([95.0, 99.0], 8.0, 0.0, 100.0) == [92.0, 100.0]
