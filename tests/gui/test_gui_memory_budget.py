"""``volvis gui --memory-budget``: the app's loading threads read the budget it was given."""

from __future__ import annotations

import volvis.gui.app
from volvis.cli.main import main
from volvis.gui.tasks import TaskRunner
from volvis.model.memory import MEMORY_BUDGET_BYTES, memory_budget_bytes


def test_a_job_runs_in_the_context_it_was_started_in(qtbot):
    runner, seen = TaskRunner(), []
    token = MEMORY_BUDGET_BYTES.set(123 * 2**20)
    try:
        runner.run("probe", lambda _task: memory_budget_bytes(), seen.append, seen.append)
    finally:
        MEMORY_BUDGET_BYTES.reset(token)
    qtbot.waitUntil(lambda: bool(seen))
    assert seen == [123 * 2**20]


def test_the_app_runs_with_the_budget_of_its_command_line(monkeypatch):
    budgets = []
    monkeypatch.setenv("QT_QPA_PLATFORM", "offscreen")
    monkeypatch.setattr(
        volvis.gui.app, "main", lambda _path, _scene: budgets.append(memory_budget_bytes())
    )
    assert main(["gui", "--memory-budget", "1GiB"]) == 0
    assert budgets == [2**30] and MEMORY_BUDGET_BYTES.get() is None
