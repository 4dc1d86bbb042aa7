"""Cross-check of lgswfs.optics.aperture against HCIPy's ELT, TMT and GMT apertures (issue 22).

HCIPy is not a dependency: run this in a separate virtual environment that has it, with the
package on the path::

    python3.11 -m venv /tmp/hcv && /tmp/hcv/bin/pip install hcipy
    PYTHONPATH=src /tmp/hcv/bin/python tools/hcipy_apertures.py [--pixels 1024]

Both apertures are evaluated at the same pixel centres (a square grid over each aperture's
circumscribed diameter) and compared: collecting area (pixels × pixel area), the fraction of the
pupil's pixels on which they disagree, and where (within one pixel of a boundary of ours, or
not). Our GMT simplifies the secondary's truss to six straight vanes (HCIPy: its diverging,
paired legs and their attachment triangle), so its pixels differ there.
"""

from __future__ import annotations

import argparse

import hcipy
import numpy as np
from scipy import ndimage

from lgswfs.optics import aperture

HCIPY = {
    "elt": hcipy.make_elt_aperture,
    "tmt": hcipy.make_tmt_aperture,
    "gmt": hcipy.make_gmt_aperture,
}


def compare(name: str, n: int) -> str:
    """One row: our and HCIPy's area on ``n`` × ``n`` pixels, and where they disagree."""
    ours = aperture.PRESETS[name]()
    d = ours.diameter * 1.002
    grid = hcipy.make_pupil_grid(n, d)
    theirs = np.asarray(HCIPY[name]()(grid)).reshape(n, n) > 0.5
    c = (np.arange(n) + 0.5 - n / 2) * d / n
    mine = ours.transmission(c) > 0.5
    pixel = (d / n) ** 2
    differ = mine != theirs
    edge = ndimage.binary_dilation(mine, iterations=1) & ~ndimage.binary_erosion(mine, iterations=1)
    return (
        f"{name}: {ours.n_segments} segments; area ours {mine.sum() * pixel:.2f} m² "
        f"(analytic {ours.area():.2f}), HCIPy {theirs.sum() * pixel:.2f} m²; "
        f"{differ.sum()} of {mine.sum()} pixels differ ({differ.sum() / mine.sum():.2%}), "
        f"{(differ & ~edge).sum()} of them more than a pixel from our boundaries"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pixels", type=int, default=1024, help="pixels across the grid")
    args = parser.parse_args()
    print(f"HCIPy {hcipy.__version__}, {args.pixels} × {args.pixels} pixels")
    for name in HCIPY:
        print(compare(name, args.pixels))


if __name__ == "__main__":
    main()
