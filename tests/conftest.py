"""Fixtures of every test: a private config folder, so no test touches the user's presets."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

#: The ``shared`` folder beside the repository: the real scans and other tools' preset files.
SHARED = Path(__file__).resolve().parents[1].parent / "shared"


def shared_folder(folder: Path, what: str) -> Path:
    """``folder`` of ../shared; a failure in CI when it is missing, a skip elsewhere."""
    if not folder.is_dir():
        message = f"{what} are not at {folder} (see the README's data section)"
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(message)
        pytest.skip(message)
    return folder


@pytest.fixture(autouse=True)
def private_config(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch):
    """Point ``XDG_CONFIG_HOME`` at a fresh folder of the test's own."""
    folder = tmp_path_factory.mktemp("config")
    monkeypatch.setenv("XDG_CONFIG_HOME", str(folder))
    return folder
