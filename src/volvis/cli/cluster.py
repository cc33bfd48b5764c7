"""``--workers N`` and ``--scheduler ADDRESS``: frames of ``render`` and ``animate`` cast on a
Dask cluster, sort-last (``volvis.render.distributed``, docs/distributed.md)."""

from __future__ import annotations

import argparse
import contextlib
from collections.abc import Iterator
from typing import Any

from volvis.cli.arguments import at_most

#: The most local worker processes ``--workers`` starts.
MAX_LOCAL_WORKERS = 256
#: Seconds to wait for a scheduler to answer (the command fails within 15 s).
CONNECT_TIMEOUT_S = 5.0


def add_cluster_arguments(parser: argparse.ArgumentParser) -> None:
    """The options that put a command's frames on a Dask cluster."""
    group = parser.add_argument_group(
        "cluster (needs dask.distributed: pip install 'volvis[cluster]')"
    ).add_mutually_exclusive_group()
    group.add_argument(
        "--workers",
        type=at_most(MAX_LOCAL_WORKERS),
        metavar="N",
        help="cast each frame on a local Dask cluster of N single-threaded worker processes, "
        "one sub-volume each (sort-last)",
    )
    group.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="cast each frame on the workers of the Dask scheduler at this address",
    )


@contextlib.contextmanager
def cluster_client(args: argparse.Namespace) -> Iterator[Any]:
    """The ``distributed.Client`` the options ask for (None without them), closed after; a
    scheduler that does not answer within :data:`CONNECT_TIMEOUT_S` is a ``ClusterError``."""
    if args.workers is None and args.scheduler is None:
        yield None
        return
    from volvis.render.distributed import connect

    client = connect(args.scheduler, args.workers, CONNECT_TIMEOUT_S)
    try:
        yield client
    finally:
        cluster = client.cluster if args.scheduler is None else None
        client.close()
        if cluster is not None:
            cluster.close()


def where(client: Any) -> str:
    """Where a command's frames were cast, for its last line ("" for this process)."""
    if client is None:
        return ""
    workers = len(client.scheduler_info(n_workers=-1)["workers"])
    return f", on {workers} Dask workers at {client.scheduler.address}"
