"""The desktop application (PySide6): widgets bound to a :class:`volvis.document.Document`.

Start it with :func:`volvis.gui.app.main`. The GUI owns no rendering logic: it edits the
document's scene and shows what the render worker returns.
"""
