"""The VTK side of ``render_vs_vtk.py``: an offscreen VTK pipeline that draws what volvis draws.

Offscreen VTK (no display): VTK >= 9.4 PyPI wheels choose the OpenGL window class at run time.
This module sets ``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow`` (unless already set) before VTK
is imported and renders with ``SetOffScreenRendering(1)``; EGL comes from Mesa (Debian packages
``libegl1 libegl-mesa0 libgl1-mesa-dri``; ``libosmesa6`` with ``vtkOSOpenGLRenderWindow`` is the
fallback). The ray casting itself runs on the CPU; OpenGL only shows the finished image.

Matching the two renderers (``docs/rendering.md``):

- camera: orthographic, parallel scale = half the image height in world units (pixel size
  ``D / (zoom * min(W, H))``), position/focal point/view-up from ``Camera.basis()``; the VTK
  image data's origin is ``-(n - 1) / 2 * spacing`` so that the volume centre is the world origin;
- sampling: ``SetSampleDistance(step_voxels * min(spacing))``, ``SetImageSampleDistance(1)``,
  ``AutoAdjustSampleDistancesOff()``, linear interpolation, scalar opacity unit distance
  ``min(spacing)`` (volvis corrects opacity per voxel step: ``1 - (1 - a) ** step_voxels``);
- MIP: VTK maps the maximum through its transfer functions, so colour = the grey window ramp and
  opacity = 1;
- shading: ambient/diffuse/specular/specular power = volvis's constants; one headlight of volvis's
  light intensity whose ambient colour is white (VTK's default light has a black ambient colour);
  one-sided lighting. Known differences of the models: VTK adds the specular term in white where
  volvis multiplies it by the sample colour (so the TFs here use near-white colours); VTK shades
  per-voxel normals quantised by its direction encoder and interpolates the shading, volvis
  interpolates the gradient; VTK lights zero-gradient samples with the ambient term only (its
  mapper does not expose the zero-normal intensities), volvis leaves them unshaded; VTK truncates
  interpolated values to its lookup table's integer steps.
"""

from __future__ import annotations

import os

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

import ctypes
import time

import numpy as np
import vtkmodules.vtkRenderingOpenGL2  # registers the OpenGL render window
import vtkmodules.vtkRenderingVolumeOpenGL2  # noqa: F401  (shows the ray-cast image)
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkMultiThreader, vtkVersion
from vtkmodules.vtkCommonDataModel import vtkImageData, vtkPiecewiseFunction
from vtkmodules.vtkRenderingCore import (
    vtkColorTransferFunction,
    vtkLight,
    vtkRenderer,
    vtkRenderWindow,
    vtkVolume,
    vtkVolumeProperty,
    vtkWindowToImageFilter,
)
from vtkmodules.vtkRenderingVolume import vtkFixedPointVolumeRayCastMapper

from volvis.model import RenderMode, RenderSettings, Shading, Volume

#: The fixed-point ray caster's 1.0 (VTKKW_FP_SCALE).
_FIXED_POINT_ONE = 32767.0


def vtk_version() -> str:
    """The version of the VTK this pipeline runs on."""
    return vtkVersion.GetVTKVersion()


def default_threads() -> int:
    """``vtkMultiThreader``'s default thread count (what the mapper uses unless told)."""
    return int(vtkMultiThreader.GetGlobalDefaultNumberOfThreads())


def vtk_image_data(volume: Volume) -> vtkImageData:
    """The volume as vtkImageData centred on the world origin (x fastest, as in ``data``)."""
    image = vtkImageData()
    image.SetDimensions(*volume.shape_xyz)
    image.SetSpacing(*volume.spacing)
    image.SetOrigin(
        *(-(n - 1) / 2.0 * s for n, s in zip(volume.shape_xyz, volume.spacing, strict=True))
    )
    scalars = numpy_to_vtk(volume.data.ravel(order="C"), deep=True)
    scalars.SetName("values")
    image.GetPointData().SetScalars(scalars)
    return image


def vtk_transfer_functions(
    settings: RenderSettings, volume: Volume
) -> tuple[vtkColorTransferFunction, vtkPiecewiseFunction]:
    """Colour and opacity functions equal to volvis's: the grey window for MIP, else ``tf1d``."""
    colour, opacity = vtkColorTransferFunction(), vtkPiecewiseFunction()
    if settings.mode is RenderMode.MIP:
        low, high = settings.window.resolve(volume.value_range)
        colour.AddRGBPoint(low, 0.0, 0.0, 0.0)
        colour.AddRGBPoint(high, 1.0, 1.0, 1.0)
        opacity.AddPoint(low, 1.0)
        opacity.AddPoint(high, 1.0)
        return colour, opacity
    for point in settings.tf1d.points:
        colour.AddRGBPoint(point.value, point.r, point.g, point.b)
        opacity.AddPoint(point.value, point.a)
    return colour, opacity


def set_vtk_camera(renderer: vtkRenderer, settings: RenderSettings, volume: Volume) -> None:
    """Point VTK's active camera exactly like volvis's orthographic camera."""
    camera = settings.camera
    right, up, view = camera.basis()
    width, height = settings.image.width, settings.image.height
    diagonal = volume.diagonal
    pixel_size = diagonal / (camera.zoom * min(width, height))
    focal = camera.pan[0] * right + camera.pan[1] * up
    vtk_camera = renderer.GetActiveCamera()
    vtk_camera.ParallelProjectionOn()
    vtk_camera.SetFocalPoint(*focal)
    vtk_camera.SetPosition(*(focal - diagonal * view))
    vtk_camera.SetViewUp(*up)
    vtk_camera.SetParallelScale(pixel_size * height / 2.0)
    vtk_camera.SetClippingRange(0.25 * diagonal, 2.0 * diagonal)


class VtkRayCaster:
    """An offscreen VTK pipeline around one volume: fixed-point ray cast mapper, headlight."""

    def __init__(self, volume: Volume, width: int, height: int) -> None:
        self.volume = volume
        self.mapper = vtkFixedPointVolumeRayCastMapper()
        self.mapper.SetInputData(vtk_image_data(volume))
        self.mapper.AutoAdjustSampleDistancesOff()
        self.mapper.SetImageSampleDistance(1.0)
        self.mapper.IntermixIntersectingGeometryOff()
        self.property = vtkVolumeProperty()
        self.property.SetInterpolationTypeToLinear()
        self.property.SetScalarOpacityUnitDistance(min(volume.spacing))
        self.actor = vtkVolume()
        self.actor.SetMapper(self.mapper)
        self.actor.SetProperty(self.property)
        self.renderer = vtkRenderer()
        self.renderer.AddVolume(self.actor)
        self.renderer.TwoSidedLightingOff()
        self.renderer.AutomaticLightCreationOff()
        self.light = vtkLight()
        self.light.SetLightTypeToHeadlight()
        self.light.SetAmbientColor(1.0, 1.0, 1.0)
        self.renderer.AddLight(self.light)
        self.window = vtkRenderWindow()
        self.window.SetOffScreenRendering(1)
        self.window.SetSize(width, height)
        self.window.AddRenderer(self.renderer)
        self.grabber = vtkWindowToImageFilter()
        self.grabber.SetInput(self.window)
        self.grabber.SetInputBufferTypeToRGB()
        self.grabber.ReadFrontBufferOff()

    @property
    def threads(self) -> int:
        """Number of threads the mapper casts rays with."""
        return int(self.mapper.GetNumberOfThreads())

    @property
    def window_class(self) -> str:
        """The OpenGL render window class VTK chose (EGL, OSMesa, X)."""
        return self.window.GetClassName()

    def configure(self, settings: RenderSettings) -> None:
        """Blend mode, transfer functions, sampling and shading of ``settings``."""
        volume = self.volume
        if settings.mode is RenderMode.MIP:
            self.mapper.SetBlendModeToMaximumIntensity()
        elif settings.mode is RenderMode.COMPOSITE:
            self.mapper.SetBlendModeToComposite()
        else:
            raise ValueError(f"VTK's fixed-point ray caster has no mode {settings.mode.value!r}")
        self.mapper.SetSampleDistance(settings.sampling.step_voxels * min(volume.spacing))
        colour, opacity = vtk_transfer_functions(settings, volume)
        self.property.SetColor(colour)
        self.property.SetScalarOpacity(opacity)
        self.configure_shading(settings.shading, settings.mode is RenderMode.COMPOSITE)
        self.renderer.SetBackground(*settings.image.background)
        self.window.SetSize(settings.image.width, settings.image.height)

    def configure_shading(self, shading: Shading, composite: bool) -> None:
        """Phong constants and a headlight equal to volvis's."""
        self.property.SetShade(int(shading.enabled and composite))
        self.property.SetAmbient(shading.ambient)
        self.property.SetDiffuse(shading.diffuse)
        self.property.SetSpecular(shading.specular)
        self.property.SetSpecularPower(shading.shininess)
        self.renderer.SetTwoSidedLighting(int(shading.two_sided))
        self.light.SetIntensity(shading.light_intensity)

    def render(self, settings: RenderSettings) -> tuple[float, np.ndarray, np.ndarray]:
        """Render one frame of ``settings``.

        Returns
        -------
        seconds, window_image, ray_cast_image
            The wall time of ``Render()``, the RGB picture VTK shows (read back from the window)
            and the mapper's own ray-cast image laid over the background, both in [0, 1].
        """
        set_vtk_camera(self.renderer, settings, self.volume)
        start = time.perf_counter()
        self.window.Render()
        seconds = time.perf_counter() - start
        return seconds, self.window_image(), self.ray_cast_image(settings.image.background)

    def window_image(self) -> np.ndarray:
        """The window's pixels as RGB in [0, 1], row 0 at the top."""
        self.grabber.Modified()
        self.grabber.Update()
        output = self.grabber.GetOutput()
        width, height, _ = output.GetDimensions()
        pixels = vtk_to_numpy(output.GetPointData().GetScalars()).reshape(height, width, -1)
        return pixels[::-1, :, :3].astype(np.float32) / 255.0

    def ray_cast_image(self, background: tuple[float, float, float]) -> np.ndarray:
        """The mapper's ray-cast image (before OpenGL shows it) over ``background``, RGB in [0, 1].

        VTK shows this image as a linearly filtered texture whose coordinates run from the first
        to the last texel centre across the whole footprint, which magnifies it by n / (n - 1)
        and resamples it; this copy is what the ray caster itself computed. It is read from the
        mapper's buffer: premultiplied RGBA, 15-bit fixed point, rows from the bottom.
        """
        image = self.mapper.GetRayCastImage()
        mem_w, mem_h = image.GetImageMemorySize()
        use_w, use_h = image.GetImageInUseSize()
        x0, y0 = image.GetImageOrigin()
        address = int(image.GetImage().split("_")[1], 16)
        buffer = (ctypes.c_uint16 * (mem_w * mem_h * 4)).from_address(address)
        rgba = np.ctypeslib.as_array(buffer).reshape(mem_h, mem_w, 4)[:use_h, :use_w]
        rgba = rgba.astype(np.float32) / _FIXED_POINT_ONE
        width, height = self.window.GetSize()
        out = np.empty((height, width, 3), dtype=np.float32)
        out[:] = background
        footprint = out[y0 : y0 + use_h, x0 : x0 + use_w]
        footprint[:] = rgba[..., :3] + (1.0 - rgba[..., 3:]) * footprint
        return out[::-1].copy()
