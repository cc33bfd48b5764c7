"""``python -m volvis.cli``: the same as the ``volvis`` command."""

from volvis.cli.main import run

run()
