"""SHA-256 of a fixed set of renders, to prove a refactoring leaves every image bit-identical.

Run it before and after a change (the "before" from a checkout of the old commit, e.g. with
``PYTHONPATH=OLD/src``) and compare the two files::

    python tools/render_digests.py -o before.json      # on the old commit
    python tools/render_digests.py --compare before.json

The set covers every mode, shading and the 2-D transfer function, orthographic and perspective
views, full (k = 1) and interactive (k = 3) frames, on 8-bit (pig8), 16-bit (the stent CT) and
float32 (a synthetic) volume. It uses only the public API (``read_volume``, ``RenderSettings``,
``render``), so it runs on any commit. Real scans come from ``../shared/data``.

The digest is of the float32 image with every zero made positive: the kernels compile with
LLVM's no-signed-zeros flag, so a pixel of 0 may be +0 or −0 (a freshly compiled MinIP kernel and
the same kernel loaded from Numba's cache differ there), which no 8-bit pixel shows.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

import volvis
from volvis.model import Camera, RenderSettings, Shading
from volvis.model.settings import ImageSettings, RenderMode, SlicerSettings
from volvis.render import render

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"

#: (case name, settings fields) applied on top of ``RenderSettings.for_volume``.
CASES = {
    "slicer": {"mode": RenderMode.SLICER},
    "slicer-tf": {"mode": RenderMode.SLICER, "slicer": SlicerSettings(offset=3.0, use_tf=True)},
    "mip": {"mode": RenderMode.MIP},
    "minip": {"mode": RenderMode.MINIP},
    "average": {"mode": RenderMode.AVERAGE},
    "composite": {"mode": RenderMode.COMPOSITE},
    "composite-shaded": {"mode": RenderMode.COMPOSITE, "shading": Shading(enabled=True)},
    "tf2d": {"mode": RenderMode.TF2D},
    "tf2d-shaded": {"mode": RenderMode.TF2D, "shading": Shading(enabled=True, two_sided=True)},
    "isosurface": {"mode": RenderMode.ISOSURFACE},
}
VIEWS = {
    "scan": Camera(),
    "turned-perspective": Camera.from_angles(
        azimuth_deg=30.0, elevation_deg=20.0, projection="perspective"
    ),
    "oblique": Camera.from_angles(azimuth_deg=-125.0, elevation_deg=-35.0, zoom=1.6),
}


def _synthetic() -> volvis.model.Volume:
    """A float32 volume: a soft ball with a ripple, anisotropic spacing."""
    z, y, x = np.mgrid[:40, :56, :48].astype(np.float32)
    radius = np.sqrt((x - 23) ** 2 + (y - 28) ** 2 + ((z - 19) * 1.4) ** 2)
    data = np.exp(-radius / 9.0) * (1.0 + 0.3 * np.sin(x / 3.0)) * 100.0
    return volvis.model.Volume(data.astype(np.float32), spacing=(1.0, 0.8, 1.4), name="ball")


def volumes() -> dict[str, volvis.model.Volume]:
    """The volumes of the set."""
    return {
        "pig8": volvis.read_volume(DATA / "pig8.fld"),
        "stent": volvis.read_volume(DATA / "stent_imageio" / "stent.npz"),
        "ball": _synthetic(),
    }


def digests() -> dict[str, str]:
    """Case name → SHA-256 of the float32 image bytes."""
    out: dict[str, str] = {}
    for volume_name, volume in volumes().items():
        for mode_name, fields in CASES.items():
            for view_name, camera in VIEWS.items():
                settings = RenderSettings.for_volume(
                    volume, camera=camera, image=ImageSettings(width=160, height=120), **fields
                )
                for k in (1, 3):
                    image = render(volume, settings, interactive=k == 3).image + np.float32(0)
                    name = f"{volume_name}/{mode_name}/{view_name}/k{k}"
                    out[name] = hashlib.sha256(np.ascontiguousarray(image).tobytes()).hexdigest()
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", type=Path, help="write the digests to this JSON file")
    parser.add_argument("--compare", type=Path, help="compare with digests written before")
    args = parser.parse_args()
    current = digests()
    if args.output:
        args.output.write_text(json.dumps(current, indent=1) + "\n")
    if args.compare:
        before = json.loads(args.compare.read_text())
        changed = sorted(name for name in before if before[name] != current.get(name))
        for name in changed:
            print(f"differs: {name}")
        print(f"{len(before) - len(changed)} of {len(before)} renders bit-identical")
        return 1 if changed else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
