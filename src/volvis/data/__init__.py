"""Built-in volumes, like ``skimage.data``: the sculpted demo scan and analytic phantoms.

:func:`demo_volume` is what the app opens first and ``--demo`` renders; :func:`make_phantom`
builds any of :data:`PHANTOMS` by name (``--phantom NAME``, a scene's ``phantom``). Every volume
is deterministic and built with NumPy from the model alone.
"""

from volvis.data.demo import demo_volume
from volvis.data.phantoms import (
    PHANTOMS,
    make_phantom,
    marschner_lobb,
    nested_shells,
    ramp,
    sphere,
)

__all__ = [
    "PHANTOMS",
    "demo_volume",
    "make_phantom",
    "marschner_lobb",
    "nested_shells",
    "ramp",
    "sphere",
]
