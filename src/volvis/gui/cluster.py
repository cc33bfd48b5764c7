"""Render on: this machine or a Dask scheduler (the Renderer tab's "Render on" field).

With a scheduler's address the app connects in the background (a scheduler that does not
answer fails after ``cli``'s 5 s, in a dialog, and the app keeps rendering here); then full
frames are cast on the cluster, sort-last (``volvis.render.distributed``), while frames during
a drag stay on this machine. The status bar says where each frame was cast and how long the
cluster took. The address is kept in the preferences and connected again at start.
"""

from __future__ import annotations

from typing import Any

from PySide6.QtCore import QObject, Signal

from volvis.gui.tasks import Task, TaskRunner
from volvis.render.distributed import ClusterFrame, connect

#: Seconds to wait for a scheduler to answer.
CONNECT_TIMEOUT_S = 5.0


class ClusterLink(QObject):
    """The app's connection to a Dask scheduler (none: frames are cast here)."""

    connected = Signal(object, str)
    """Connected: the ``distributed.Client`` (None: back to this machine) and a description."""
    failed = Signal(str, str)
    """Could not connect: the address and why."""

    def __init__(self, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.client: Any = None
        self.address = ""
        self._runner = TaskRunner(self)

    @property
    def busy(self) -> bool:
        """Whether a connection is being made."""
        return self._runner.busy

    def connect_to(self, address: str) -> None:
        """Connect to the scheduler at ``address`` in the background ("" : this machine)."""
        address = address.strip()
        if address == self.address and not self._runner.busy:
            return
        self._drop()
        if not address:
            self.connected.emit(None, "this machine")
            return

        def job(_task: Task) -> Any:
            return connect(address, None, CONNECT_TIMEOUT_S)

        def done(client: Any) -> None:
            self.client, self.address = client, address
            self.connected.emit(client, describe(client))

        def error(problem: BaseException) -> None:
            self.failed.emit(address, str(problem))

        self._runner.run("connect", job, done, error)

    def close(self) -> None:
        """Close the connection (the app quits)."""
        self._runner.cancel()
        self._drop()

    def _drop(self) -> None:
        client, self.client, self.address = self.client, None, ""
        if client is not None:
            client.close()


def describe(client: Any) -> str:
    """The cluster of ``client``: its scheduler and workers."""
    workers = len(client.scheduler_info(n_workers=-1)["workers"])
    return f"the Dask cluster at {client.scheduler.address} ({workers} workers)"


def where_text(frame: ClusterFrame | None) -> str:
    """The status bar's "where" of a frame: "" for one cast here."""
    if frame is None:
        return ""
    return f"{frame.workers} Dask workers · cluster {frame.cluster_s * 1000:.0f} ms"
