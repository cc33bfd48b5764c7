"""The example notebook runs top to bottom in a real kernel and produces its images."""

from __future__ import annotations

import base64
from pathlib import Path

import pytest
from tests.conftest import SHARED, shared_folder

from volvis.io.png import read_png_scene

nbclient = pytest.importorskip("nbclient", reason="needs the test extra (nbclient, ipykernel)")
nbformat = pytest.importorskip("nbformat", reason="needs the test extra (nbformat)")

NOTEBOOK = Path(__file__).resolve().parents[2] / "examples" / "explore.ipynb"
#: Seconds a cell may take (the whole notebook takes seconds; a cold kernel cache longer).
CELL_TIMEOUT_S = 300


def outputs(notebook) -> list[dict]:
    return [
        output for cell in notebook.cells if cell.cell_type == "code" for output in cell.outputs
    ]


@pytest.mark.data
def test_the_example_notebook_runs_and_shows_its_pictures(tmp_path, monkeypatch):
    data = shared_folder(SHARED / "data", "the real scans")
    monkeypatch.setenv("VOLVIS_DATA", str(data))
    monkeypatch.setenv("VOLVIS_NOTEBOOK_OUTPUT", str(tmp_path))
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        notebook,
        timeout=CELL_TIMEOUT_S,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOK.parent)}},
    )
    client.execute()  # raises CellExecutionError on the first cell that fails

    produced = outputs(notebook)
    assert not [output for output in produced if output.output_type == "error"]
    pngs = [
        output.data["image/png"] for output in produced if "image/png" in output.get("data", {})
    ]
    assert len(pngs) >= 3  # the explorer's static frame, the edited TF, the saved scene
    html = "".join(output.data.get("text/html", "") for output in produced if "data" in output)
    assert html.count("data:image/png;base64,") >= 6  # four modes, then two settings
    widgets = [
        o for o in produced if "application/vnd.jupyter.widget-view+json" in o.get("data", {})
    ]
    assert widgets, "volvis.show displays a widget"

    saved = tmp_path / "pig8-explored.png"
    scene = read_png_scene(saved)
    assert Path(scene.volume.path).name == "pig8.fld"
    shown = tmp_path / "shown.png"
    shown.write_bytes(base64.b64decode(pngs[-1]))
    assert read_png_scene(shown).settings == scene.settings
