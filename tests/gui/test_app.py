"""Starting the application: no display gives one helpful line instead of a Qt crash."""

from __future__ import annotations

from volvis.gui import app


def everything(_name: str) -> str:
    return "found"


def nothing(_name: str) -> None:
    return None


def test_no_display_on_linux_is_explained_in_one_line():
    problem = app.display_problem({}, "linux", everything)
    assert problem is not None and "\n" not in problem
    assert "DISPLAY" in problem and "volvis render" in problem


def test_missing_x11_libraries_are_named_instead_of_a_qt_abort():
    problem = app.display_problem({"DISPLAY": ":0"}, "linux", nothing)
    assert problem is not None and "\n" not in problem
    assert "libxcb-cursor0" in problem and "volvis render" in problem


def test_a_display_or_another_platform_is_fine():
    assert app.display_problem({"DISPLAY": ":0"}, "linux", everything) is None
    assert app.display_problem({"WAYLAND_DISPLAY": "wayland-0"}, "linux", nothing) is None
    assert app.display_problem({"QT_QPA_PLATFORM": "offscreen"}, "linux", nothing) is None
    assert app.display_problem({}, "darwin", nothing) is None


def test_main_without_a_display_returns_2_and_says_why(monkeypatch, capsys):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(app.sys, "platform", "linux")
    assert app.main() == 2
    assert "volvis render" in capsys.readouterr().err


def test_the_start_up_objects_are_left_out_of_later_collections():
    import gc

    gc.unfreeze()
    try:
        app.freeze_start_up_objects()
        assert gc.get_freeze_count() > 0
        made_later = [[]]
        made_later[0].append(made_later)  # a cycle made afterwards is still collected
        del made_later
        assert gc.collect() > 0
    finally:
        gc.unfreeze()
