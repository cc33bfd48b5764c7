"""In a real browser: JupyterLab on localhost, the notebook's view in headless Chromium (Debian's
package, driven over the Chrome DevTools Protocol): the view shows a picture, a drag turns the
camera, and the full frame arrives after the pause."""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from tests.conftest import SHARED, shared_folder

pytestmark = [pytest.mark.browser, pytest.mark.data]

#: Seconds to wait for JupyterLab, Chromium, the kernel and the first frame.
START_TIMEOUT_S = 120
#: Seconds to wait for the full frame after the drag (the idle pause is 1 s).
FULL_FRAME_TIMEOUT_S = 30
TOKEN = "volvis-browser-test"
VIEW = "div.renderview-wrapper img"
#: JavaScript: whether the notebook's kernel is started and idle (JupyterLab's status bar).
KERNEL_IDLE = "() => document.body.innerText.includes('(ipykernel) | Idle')"
#: JavaScript: whether an HTML widget's text (the explorer's status line) starts with %s.
STATUS_STARTS = (
    "() => [...document.querySelectorAll('.widget-html-content')]"
    ".some(e => e.innerText.startsWith(%s))"
)
CELL = """import volvis
explorer = volvis.show({path!r}, image={{"width": 256, "height": 256}})
explorer"""


def chromium() -> str:
    """Debian's Chromium; a skip (a failure in CI) where it is not installed."""
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    message = "Chromium is not installed (apt-get install -y chromium; tools/install.sh --test)"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(message)
    pytest.skip(message)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def wait_for_url(url: str, timeout_s: float, process: subprocess.Popen) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"{process.args[0]} exited with status {process.returncode}")
        with contextlib.suppress(OSError), urllib.request.urlopen(url, timeout=2):
            return
        time.sleep(0.3)
    raise TimeoutError(f"{url} did not answer within {timeout_s} s")


@contextlib.contextmanager
def running(args: list[str], log: Path, env: dict[str, str]):
    with open(log, "wb") as stream:
        process = subprocess.Popen(args, stdout=stream, stderr=subprocess.STDOUT, env=env)
    try:
        yield process
    finally:
        process.terminate()
        try:
            process.wait(10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(10)


def write_notebook(folder: Path, volume_path: Path) -> str:
    import nbformat

    notebook = nbformat.v4.new_notebook()
    notebook.cells = [nbformat.v4.new_code_cell(CELL.format(path=str(volume_path)))]
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3"}
    nbformat.write(notebook, folder / "view.ipynb")
    return "view.ipynb"


def picture(element) -> np.ndarray:
    import io

    with Image.open(io.BytesIO(element.screenshot())) as image:
        return np.asarray(image.convert("RGB")).astype(np.int16)


def status_text(page) -> str:
    return page.locator(".widget-html-content").filter(has_text="ms").first.inner_text()


@pytest.fixture
def lab(tmp_path):
    """JupyterLab serving ``tmp_path`` and a notebook showing pig8; yields its URL."""
    pytest.importorskip("jupyterlab", reason="needs the test extra (jupyterlab)")
    data = shared_folder(SHARED / "data", "the real scans")
    name = write_notebook(tmp_path, data / "pig8.fld")
    port = free_port()
    env = {
        **os.environ,
        "JUPYTER_CONFIG_DIR": str(tmp_path / "config"),
        "JUPYTER_RUNTIME_DIR": str(tmp_path / "runtime"),
        "JUPYTERLAB_WORKSPACES_DIR": str(tmp_path / "workspaces"),
    }
    args = [
        sys.executable, "-m", "jupyter", "lab", "--no-browser", f"--port={port}",
        "--ServerApp.ip=127.0.0.1", f"--IdentityProvider.token={TOKEN}",
        f"--ServerApp.root_dir={tmp_path}", "--allow-root",
        "--LabApp.news_url=", "--LabApp.check_for_updates_class=jupyterlab.NeverCheckForUpdate",
    ]  # fmt: skip
    with running(args, tmp_path / "jupyterlab.log", env) as process:
        wait_for_url(f"http://127.0.0.1:{port}/api/status?token={TOKEN}", START_TIMEOUT_S, process)
        yield f"http://127.0.0.1:{port}/lab/tree/{name}?token={TOKEN}&reset"


@pytest.fixture
def page(tmp_path):
    """A page of headless Chromium, connected over the DevTools protocol."""
    executable = chromium()
    playwright_api = pytest.importorskip("playwright.sync_api", reason="needs playwright")
    port = free_port()
    args = [
        executable, "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
        f"--remote-debugging-port={port}", f"--user-data-dir={tmp_path / 'chromium'}",
        "--window-size=1400,1000", "about:blank",
    ]  # fmt: skip
    with running(args, tmp_path / "chromium.log", dict(os.environ)) as process:
        wait_for_url(f"http://127.0.0.1:{port}/json/version", START_TIMEOUT_S, process)
        with playwright_api.sync_playwright() as playwright:
            browser = playwright.chromium.connect_over_cdp(f"http://127.0.0.1:{port}")
            context = browser.contexts[0] if browser.contexts else browser.new_context()
            page = context.new_page()
            page.set_viewport_size({"width": 1400, "height": 1000})
            yield page
            browser.close()


def run_first_cell(page, url: str) -> None:
    """Open the notebook, wait for its kernel and run its cell."""
    timeout_ms = START_TIMEOUT_S * 1000
    page.goto(url, timeout=timeout_ms)
    page.wait_for_selector(".jp-Notebook .jp-Cell .cm-content", timeout=timeout_ms)
    page.wait_for_function(KERNEL_IDLE, timeout=timeout_ms)
    page.locator(".jp-Notebook .jp-Cell .cm-content").first.click()
    page.keyboard.press("Shift+Enter")


def wait_for_status(page, prefix: str, timeout_s: float) -> None:
    """Wait until the explorer's status line starts with ``prefix``."""
    page.wait_for_function(STATUS_STARTS % repr(prefix), timeout=timeout_s * 1000)


def test_the_view_shows_turns_with_a_drag_and_refines_after_the_pause(lab, page, tmp_path):
    run_first_cell(page, lab)
    view = page.locator(VIEW).first
    view.wait_for(state="visible", timeout=START_TIMEOUT_S * 1000)
    page.wait_for_function(
        f"() => {{ const i = document.querySelector({VIEW!r}); return i && i.naturalWidth > 1; }}",
        timeout=START_TIMEOUT_S * 1000,
    )
    wait_for_status(page, "full", START_TIMEOUT_S)
    time.sleep(0.5)  # jupyter_rfb's lossless redraw of the first frame
    before = picture(view)
    Image.fromarray(before.astype(np.uint8)).save(tmp_path / "before.png")
    assert before.std() > 10, "the view is blank"

    box = view.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for step in range(1, 11):
        page.mouse.move(x + 8 * step, y + 3 * step)
        time.sleep(0.03)
    seen = set()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and not any("res" in text for text in seen):
        seen.add(status_text(page))
        time.sleep(0.02)
    during = picture(view)
    page.mouse.up()
    Image.fromarray(during.astype(np.uint8)).save(tmp_path / "during.png")
    assert any("res" in text for text in seen), f"no k×k frame while dragging: {seen}"
    assert np.abs(during - before).mean() > 3, "the drag did not change the picture"

    wait_for_status(page, "full", FULL_FRAME_TIMEOUT_S)
    time.sleep(0.6)  # the lossless PNG follows the JPEG after 0.3 s
    after = picture(view)
    Image.fromarray(after.astype(np.uint8)).save(tmp_path / "after.png")
    page.screenshot(path=str(tmp_path / "page.png"))
    assert after.std() > 10
    assert np.abs(after - before).mean() > 3, "the camera did not move"
    assert np.abs(after - during).mean() > 0.5, "the full frame did not replace the k×k one"
