"""Numba kernels, one module per technique; kernels take arrays, scalars and flat named tuples of
them (records, ``rays.record``, where a group of numbers must travel inside one: Numba's
parallel loops take no nested tuple).

Each technique has a per-ray *march* function,
``march(grid, ox, oy, oz, ix, iy, iz, t_in, t_out, t_first, stop, dx, dy, dz, params, hint)
-> (r, g, b, a, samples, hint)`` (the voxels as ``sampling.grid_of`` gives them, the index-space
ray origin and direction, its interval inside the box, the ray parameter before which nothing
can be visible (``ray_starts``), an opacity at which the ray stops (``cast.View.stops``; the
compositing march reads it), the unit world direction, a tuple of the arrays and scalars the
technique needs, and a hint passed on from the previous ray of the row, see ``cast``; it returns
the ray's premultiplied colour and opacity, the samples taken and the hint for the next ray), a
row function ``row(image, block_row, view, grid, params)`` that casts one block row with it, and
a parallel kernel ``kernel(image, counts, frame, grid, params)`` (``frame`` a ``cast.Frame``)
that casts block rows ``frame.row_start .. frame.row_stop - 1`` of the float32 ``image (H, W,
3)`` (over the background; ``(H, W, 4)``: premultiplied colour and opacity) with it on
``frame.threads`` threads (block size ``frame.k``, ``k = 1`` is a full frame) and
writes the samples taken per block row into ``counts``. ``params`` is the technique's own named
tuple (``CompositeParams`` …), built by ``volvis.render.arguments``. Besides the techniques,
``rgba8`` converts a frame to 8 bits and ``layers`` lays one frame over another.
"""
