"""The ``volvis`` command line: thin commands over the model, the readers and the renderer."""

from volvis.cli.main import main, run

__all__ = ["main", "run"]
