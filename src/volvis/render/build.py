"""The build that renders here: volvis, the renderer's sources, Numba, llvmlite and the CPU.

The kernels compile with fast-math reassociation and contraction for the CPU they run on, so a
scene renders bit for bit only on the same build and CPU; every PNG records this description
in its scene (``Scene.build``) so that ``volvis rerender`` can say which case it is in.
"""

from __future__ import annotations

import functools
from importlib import metadata

import llvmlite
import llvmlite.binding
import numba
from numba.core import config

from volvis.model.scene import RenderBuild
from volvis.render.kernel_cache import source_hash


@functools.cache
def current_build() -> RenderBuild:
    """The build of this process: volvis as installed, and the CPU Numba compiles for
    (``NUMBA_CPU_NAME``, else the host's)."""
    return RenderBuild(
        volvis=metadata.version("volvis"),
        sources=source_hash(),
        numba=numba.__version__,
        llvmlite=llvmlite.__version__,
        cpu=config.CPU_NAME or llvmlite.binding.get_host_cpu_name(),
    )
