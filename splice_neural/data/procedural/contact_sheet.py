"""Render a contact sheet of procedural shapes, coloured by part.

Usage::

    python -m splice_neural.data.procedural.contact_sheet OUT.png [--per-category 12]

A small software renderer: orthographic three-quarter view from the front-right
(+z, +x, above), a NumPy z-buffer, Lambert shading, part boundaries darkened; the
pictures are laid out and titled with matplotlib.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from splice_neural.data.procedural import CATEGORIES, generate
from splice_neural.data.segmented_mesh import SegmentedMesh

_LIGHT = np.array([0.4, 0.8, 0.45]) / np.linalg.norm([0.4, 0.8, 0.45])


def view_basis(azimuth_deg: float = 35.0, elevation_deg: float = 25.0) -> np.ndarray:
    """(3, 3) rows: screen right, screen up, towards the camera."""
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    toward = np.array([math.sin(az) * math.cos(el), math.sin(el), math.cos(az) * math.cos(el)])
    right = np.cross([0.0, 1.0, 0.0], toward)
    right /= np.linalg.norm(right)
    return np.stack([right, np.cross(toward, right), toward])


def rasterize(
    mesh: SegmentedMesh,
    basis: np.ndarray,
    palette: np.ndarray,
    size: int = 256,
    half_width: float | None = None,
) -> np.ndarray:
    """Z-buffered, Lambert-shaded picture of a mesh coloured by part.

    Args:
        mesh: shape in the canonical frame (fits in [-0.5, 0.5]^3).
        basis: (3, 3) from :func:`view_basis`.
        palette: (P, 4) RGBA part colours, cycled by part id.
        size: image side in pixels.
        half_width: half the visible square, in mesh units, centred on the origin;
            ``None`` fits the square to the shape's projection (with a small margin).

    Returns:
        (size, size, 3) float RGB in [0, 1]; part boundaries and the silhouette are
        darkened.
    """
    tri = mesh.vertices[mesh.faces]  # (F, 3, 3)
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normals, axis=1)
    visible = (normals @ basis[2] > 0) & (length > 1e-12)
    shade = 0.35 + 0.65 * np.clip((normals[visible] / length[visible, None]) @ _LIGHT, 0, 1)
    part_ids = mesh.face_part[visible]
    colours = palette[part_ids % len(palette), :3] * shade[:, None]
    screen = tri[visible] @ basis.T  # (F', 3, 3): right, up, depth
    if half_width is None:
        flat = mesh.vertices @ basis[:2].T
        lo, hi = flat.min(axis=0), flat.max(axis=0)
        centre, half_width = (lo + hi) / 2, 0.54 * float((hi - lo).max())
    else:
        centre = np.zeros(2)
    px = (screen[..., 0] - centre[0] + half_width) / (2 * half_width) * size
    py = (half_width - screen[..., 1] + centre[1]) / (2 * half_width) * size
    depth = screen[..., 2]

    image = np.ones((size, size, 3))
    zbuf = np.full((size, size), -np.inf)
    pbuf = np.full((size, size), -1)
    for i in range(len(px)):
        (x0, x1, x2), (y0, y1, y2) = px[i], py[i]
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if abs(area) < 1e-9:
            continue
        c0, c1 = max(int(min(x0, x1, x2)), 0), min(int(max(x0, x1, x2)) + 1, size)
        r0, r1 = max(int(min(y0, y1, y2)), 0), min(int(max(y0, y1, y2)) + 1, size)
        if c0 >= c1 or r0 >= r1:
            continue
        gx = np.arange(c0, c1)[None, :] + 0.5
        gy = np.arange(r0, r1)[:, None] + 0.5
        w0 = ((x1 - gx) * (y2 - gy) - (x2 - gx) * (y1 - gy)) / area
        w1 = ((x2 - gx) * (y0 - gy) - (x0 - gx) * (y2 - gy)) / area
        w2 = 1.0 - w0 - w1
        z = w0 * depth[i, 0] + w1 * depth[i, 1] + w2 * depth[i, 2]
        window = zbuf[r0:r1, c0:c1]
        hit = (w0 >= -1e-6) & (w1 >= -1e-6) & (w2 >= -1e-6) & (z > window)
        window[hit] = z[hit]
        image[r0:r1, c0:c1][hit] = colours[i]
        pbuf[r0:r1, c0:c1][hit] = part_ids[i]
    edge = np.zeros((size, size), dtype=bool)
    edge[:, 1:] |= pbuf[:, 1:] != pbuf[:, :-1]
    edge[1:, :] |= pbuf[1:, :] != pbuf[:-1, :]
    image[edge] *= 0.55
    return image


def render_sheet(meshes: Sequence[SegmentedMesh], out: Path, columns: int = 6) -> None:
    """Draw meshes in a grid, one per cell, titled with source and part count."""
    from splice_neural.figures import colormap, new_figure

    rows = math.ceil(len(meshes) / columns)
    fig = new_figure("the contact sheet", figsize=(columns * 2.6, rows * 2.8))
    axes = fig.subplots(rows, columns, squeeze=False)
    basis = view_basis()
    palette = colormap("tab20")(np.arange(20))
    for ax, mesh in zip(axes.flat, meshes, strict=False):
        ax.imshow(rasterize(mesh, basis, palette), interpolation="antialiased")
        ax.set_title(f"{mesh.source.removeprefix('procedural:')}  ({mesh.n_parts} parts)", fontsize=8)
    for ax in axes.flat:
        ax.set_axis_off()
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=80)


def main(argv: Sequence[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="PNG file to write")
    parser.add_argument("--per-category", type=int, default=12)
    parser.add_argument("--start-seed", type=int, default=0)
    parser.add_argument("--categories", nargs="*", default=list(CATEGORIES))
    args = parser.parse_args(argv)
    meshes = [generate(category, args.start_seed + i) for category in args.categories for i in range(args.per_category)]
    render_sheet(meshes, args.out)


if __name__ == "__main__":
    main()
