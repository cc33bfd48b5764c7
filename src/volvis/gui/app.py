"""The entry point of the desktop application (``volvis``, ``volvis gui PATH``, ``volvis PATH``).

This module imports Qt only inside :func:`main`, so the command line can import it where
PySide6 is missing and still print a helpful line.
"""

from __future__ import annotations

import ctypes.util
import gc
import os
import sys
from collections.abc import Callable, Mapping

#: What to use instead of the window when there is no display.
HEADLESS_HINT = "render images without a window with `volvis render`"
#: System libraries Qt's X11 platform plugin needs (it aborts without them): name → package.
XCB_LIBRARIES = {
    "xcb-cursor": "libxcb-cursor0",
    "xcb-icccm": "libxcb-icccm4",
    "xcb-keysyms": "libxcb-keysyms1",
    "xkbcommon-x11": "libxkbcommon-x11-0",
}


def missing_xcb_packages(
    find_library: Callable[[str], str | None] = ctypes.util.find_library,
) -> list[str]:
    """Debian/Ubuntu packages of the X11 libraries Qt needs that this system lacks."""
    return [package for library, package in XCB_LIBRARIES.items() if find_library(library) is None]


def display_problem(
    environ: Mapping[str, str] | None = None,
    platform: str | None = None,
    find_library: Callable[[str], str | None] = ctypes.util.find_library,
) -> str | None:
    """Why no window can open here (one line), or None when a display looks available."""
    environ = os.environ if environ is None else environ
    platform = sys.platform if platform is None else platform
    if environ.get("QT_QPA_PLATFORM") not in (None, "", "xcb") or not platform.startswith("linux"):
        return None
    if environ.get("WAYLAND_DISPLAY") and not environ.get("QT_QPA_PLATFORM"):
        return None
    if not environ.get("DISPLAY"):
        return f"volvis: no display found (DISPLAY is not set); {HEADLESS_HINT}"
    missing = missing_xcb_packages(find_library)
    if missing:
        return (
            "volvis: Qt needs these system libraries to open a window: "
            f"{' '.join(missing)} (e.g. apt-get install {' '.join(missing)}); {HEADLESS_HINT}"
        )
    return None


def freeze_start_up_objects() -> None:
    """Collect, then leave the objects made while starting (Qt's and Numba's modules, the
    window) out of the garbage collector's later passes (``gc.freeze``).

    A full collection over them took 90–130 ms, holding the interpreter, and came during the
    first drag; what the session makes afterwards is collected as usual.
    """
    gc.collect()
    gc.freeze()


def main(path: str | None = None, scene: str | None = None) -> int:
    """Open the window on ``scene``, else ``path``, else the built-in demo; run until it closes.

    Returns the process exit status: 0 after a normal quit, 2 when no window can be shown.
    """
    problem = display_problem()
    if problem is not None:
        print(problem, file=sys.stderr)
        return 2
    from volvis.render.warmup import ready_compiler_in_background

    compiler = ready_compiler_in_background()  # while Qt and the window's modules import
    try:
        from PySide6.QtWidgets import QApplication

        from volvis.gui.main_window import MainWindow
    except ImportError as error:
        print(
            f"volvis: the desktop application needs PySide6 ({error}); {HEADLESS_HINT}",
            file=sys.stderr,
        )
        return 2
    app = QApplication.instance() or QApplication([sys.argv[0] if sys.argv else "volvis"])
    app.setApplicationName("volvis")
    app.setOrganizationName("volvis")
    window = MainWindow()
    compiler.join()
    freeze_start_up_objects()
    window.show()
    if scene is not None:
        window.open_scene(scene)
    elif path is not None:
        window.open_path(path)
    else:
        window.open_demo()
    return int(app.exec())
