"""``volvis explore``: one HTML page with every technique's image, scene and measured timing."""

from __future__ import annotations

import base64
import io
from html.parser import HTMLParser

import numpy as np
from PIL import Image
from tests.cli.conftest import SIZE

from volvis.io.png import SCENE_KEY, read_png_scene
from volvis.model import Volume
from volvis.model.scene import Scene

TECHNIQUES = {
    "slicer": "slicer",
    "mip": "mip",
    "composite": "composite",
    "tf2d": "tf2d",
    "tf2d_shaded": "tf2d",
}


class ReportParser(HTMLParser):
    """Collects the images, scene blocks, measured table cells and metadata of a report."""

    def __init__(self) -> None:
        super().__init__()
        self.images: dict[str, str] = {}
        self.scenes: dict[str, str] = {}
        self.measured: dict[tuple[str, str], float] = {}
        self.cells: dict[str, list[str]] = {}
        self.svgs = 0
        self._stack: list[tuple[str, dict[str, str]]] = []
        self._table: str | None = None
        self._row: str | None = None

    def handle_starttag(self, tag, attrs):
        attributes = {k: v or "" for k, v in attrs}
        if tag == "img":
            self.images[attributes["data-technique"]] = attributes["src"]
            return
        if tag == "svg":
            self.svgs += 1
        if tag == "table":
            self._table = attributes.get("id")
            self.cells[self._table] = []
        if tag == "tr":
            self._row = attributes.get("data-technique")
        if tag == "td" and attributes.get("class") == "measured" and self._table == "table-4-1":
            self.measured[(self._row, attributes["data-kind"])] = float(attributes["data-ms"])
        self._stack.append((tag, attributes))

    def handle_endtag(self, tag):
        while self._stack:
            if self._stack.pop()[0] == tag:
                break
        if tag == "table":
            self._table = None

    def handle_data(self, data):
        if not self._stack:
            return
        tag, attributes = self._stack[-1]
        if tag == "pre" and "scene" in attributes.get("class", ""):
            key = attributes["data-technique"]
            self.scenes[key] = self.scenes.get(key, "") + data
        elif self._table is not None and tag in ("td", "th"):
            self.cells[self._table].append(data)


def test_explore_writes_a_report_with_every_technique_and_measured_timings(
    volvis, npy_volume, tmp_path
):
    folder = tmp_path / "report"
    result = volvis("explore", npy_volume, "--size", SIZE, "--repeats", "2", "-o", folder)
    assert result.code == 0, result.err
    page = folder / "index.html"
    parser = ReportParser()
    parser.feed(page.read_text(encoding="utf-8"))

    assert set(parser.images) == set(TECHNIQUES)
    for key, mode in TECHNIQUES.items():
        src = parser.images[key]
        assert src.startswith("data:image/png;base64,")
        with Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1]))) as image:
            assert image.size == (48, 40)
            embedded = Scene.from_json(image.text[SCENE_KEY])
            pixels = np.asarray(image.convert("RGB"))
        assert embedded.settings.mode == mode
        assert pixels.max() > 0, f"the {key} image shows nothing"
        assert Scene.from_json(parser.scenes[key]) == embedded
        assert read_png_scene(folder / f"{key}.png") == embedded
        assert parser.measured[(key, "full")] > 0
        assert parser.measured[(key, "interactive")] > 0
    assert read_png_scene(folder / "tf2d_shaded.png").settings.shading.enabled
    assert not read_png_scene(folder / "tf2d.png").settings.shading.enabled

    metadata = " ".join(parser.cells["metadata"])
    assert Volume(np.load(npy_volume)).sha256 in metadata and "22 × 18 × 14" in metadata
    table = parser.cells["table-4-1"]
    for rating in ("Slicer", "MIP", "Compositing", "2-D transfer function", "Low/medium"):
        assert rating in table
    assert parser.svgs == 2, "the value histogram and the 2-D histogram"


def test_explore_images_render_again_bit_for_bit(volvis, npy_volume, tmp_path):
    folder = tmp_path / "report"
    assert volvis("explore", npy_volume, "--size", SIZE, "--repeats", "1", "-o", folder).code == 0
    result = volvis("rerender", folder / "composite.png", "-o", tmp_path / "again.png")
    assert result.code == 0 and "bit for bit (same build and CPU)" in result.out


def test_explore_refuses_zero_repeats(volvis, npy_volume, tmp_path):
    result = volvis("explore", npy_volume, "--repeats", "0", "-o", tmp_path / "r")
    assert result.code == 2 and "--repeats must be at least 1" in result.err
    assert not (tmp_path / "r").exists()
