"""Camera → ray parameters in the volume's index space (docs/rendering.md, "Camera and rays")."""

from __future__ import annotations

import math

import numpy as np

from volvis.model.camera import Camera, Projection
from volvis.model.volume import Volume

#: Layout of the ray-parameter vector the kernels read (all float64).
#: 0:3 origin of pixel (0, 0), 3:6 origin step per column, 6:9 per row (world);
#: 9:12 direction of pixel (0, 0), 12:15 per column, 15:18 per row (world, not normalised);
#: 18:21 1 / spacing, 21:24 index of the world origin ((n - 1) / 2), 24 smallest t (−inf or 0),
#: 25:28 unit view direction (world).
RAY_PARAMS = 28


def ray_parameters(
    volume: Volume, grid_shape_zyx: tuple[int, ...], camera: Camera, width: int, height: int
) -> np.ndarray:
    """Pack the rays of a ``width × height`` image seen by ``camera`` into one float64 vector.

    ``grid_shape_zyx`` is the shape of the array the kernels sample (see ``kernel_data``).
    """
    right, up, view = camera.basis()
    diagonal = volume.diagonal
    shorter = min(width, height)
    centre = camera.pan[0] * right + camera.pan[1] * up
    # Pixel (row i, column j) has image-plane coordinates u' = j + 0.5 - W/2, v' = H/2 - i - 0.5.
    u0, v0 = 0.5 - width / 2.0, height / 2.0 - 0.5
    params = np.zeros(RAY_PARAMS)
    if camera.projection is Projection.ORTHOGRAPHIC:
        pixel = diagonal / (camera.zoom * shorter)
        params[0:3] = centre + pixel * (u0 * right + v0 * up)
        params[3:6] = pixel * right
        params[6:9] = -pixel * up
        params[9:12] = view
        params[24] = -math.inf
    else:
        half_fov = math.radians(camera.fov_deg) / 2.0
        distance = diagonal / (2.0 * math.tan(half_fov))
        scale = (math.tan(half_fov) / camera.zoom) * 2.0 / shorter
        params[0:3] = centre - distance * view
        params[9:12] = view + scale * (u0 * right + v0 * up)
        params[12:15] = scale * right
        params[15:18] = -scale * up
        params[24] = 0.0
    params[18:21] = 1.0 / np.asarray(volume.spacing)
    params[21:24] = (np.asarray(grid_shape_zyx[::-1], dtype=np.float64) - 1) / 2.0
    params[25:28] = view
    return params
