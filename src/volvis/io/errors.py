"""The one exception (and the one warning) every volume reader raises."""

from __future__ import annotations

import os


class VolumeReadError(ValueError):
    """A volume file or folder could not be read.

    Parameters
    ----------
    path
        The file or folder that was being read.
    problem
        What is wrong with it, in words a user can act on.

    The message is ``"<path>: <problem>"``.
    """

    def __init__(self, path: str | os.PathLike[str], problem: str) -> None:
        self.path = os.fspath(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")

    def __reduce__(self) -> tuple[type, tuple[str, str]]:
        return (type(self), (self.path, self.problem))


class DataOutsideFolder(VolumeReadError):
    """A header names a data file outside its own folder, which is read only when allowed
    (``read_volume(..., allow_outside_folder=True)``)."""


class VolumeReadWarning(UserWarning):
    """A volume was read, but something in the file was wrong and has been worked around."""
